"""The student policy shared by distillation and fine-tuning (the paper's Fig. 2).

Each depth image goes through one CNN (weights shared by the cameras) to a 64-d feature; the features and the
proprioception feed a memory block (2-layer LSTM); its output, concatenated with proprioception and command, feeds a
3-layer ELU MLP that outputs the 12 joint actions.

`StudentModel` is an rsl_rl 6.1 model class (`"stages.models:StudentModel"`): rsl_rl's `Distillation` builds it as the
student (obs set "student") and `PPO` as the actor (obs set "actor") from the same kwargs, so both produce identical
state-dict keys and fine-tuning loads the foundation exactly (`stages.models_io.load_student_weights`).
"""

from __future__ import annotations

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP, HiddenState
from rsl_rl.utils import unpad_trajectories

from stages.models_encoder import DepthEncoder, FrameFeatureCache, encode_trajectories
from stages.models_memory import make_memory

PERCEPTIONS = ("depth", "elevation")


class StudentModel(MLPModel):
    """Depth CNN -> memory -> MLP; usable as rsl_rl student, actor, or (without distribution) a plain regressor.

    Observation sets: exactly one image group `(N, cameras, H, W)` (depth) and any flat groups. The flat groups in
    `head_obs` (default: all) go to the MLP head beside the memory's output; those in `memory_obs` (proprioception) go
    to the memory. Flat groups are normalized together when `obs_normalization` is on (rsl_rl's
    `update_normalization` keeps the statistics).

    `reconstruct` (a flat group of the env's observations, e.g. `elevation_fine`): a decoder predicts it from the
    memory's output; distillation adds its squared error to the imitation loss (`reconstruction_loss`), so the memory
    is taught to hold the terrain the images showed (a belief decoder, as in Miki et al. 2022).

    `perception="elevation"`: no image group and no CNN; the memory reads the flat groups in `memory_obs` (the
    expert's elevation map among them). The same DAgger and memory with the expert's perception tells what the depth
    images cost a skill.
    """

    is_recurrent: bool = True

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (256, 128),
        activation: str = "elu",
        obs_normalization: bool = True,
        distribution_cfg: dict | None = None,
        memory_obs: tuple[str, ...] | list[str] = ("proprio",),
        cnn_channels: tuple[int, ...] | list[int] = (8, 16, 32),
        cnn_kernels: tuple[int, ...] | list[int] = (5, 3, 3),
        pool: str = "stride",
        cnn_fc_dims: tuple[int, ...] | list[int] = (128, 64),
        cnn_activation: str = "elu",
        memory: str = "lstm",
        memory_hidden_dim: int = 128,
        memory_num_layers: int = 2,
        reuse_features: bool = True,
        perception: str = "depth",
        head_obs: tuple[str, ...] | list[str] | None = None,
        reconstruct: str | None = None,
    ) -> None:
        if perception not in PERCEPTIONS:
            raise ValueError(f"student ({obs_set}): perception must be one of {PERCEPTIONS}, got {perception!r}")
        groups_1d, dims_1d, image_group = self._split_groups(obs, obs_groups, obs_set, perception == "depth")
        head_obs = tuple(groups_1d if head_obs is None else head_obs)
        for field, names in (("memory_obs", memory_obs), ("head_obs", head_obs)):
            if unknown := [g for g in names if g not in groups_1d]:
                raise ValueError(f"student ({obs_set}): {field} {unknown} are not flat groups of {groups_1d}")
        encoder, memory_in = None, sum(d for g, d in zip(groups_1d, dims_1d) if g in memory_obs)
        if image_group is not None:
            num_cameras, height, width = obs[image_group].shape[1:]
            encoder = DepthEncoder((height, width), tuple(cnn_channels), tuple(cnn_kernels), pool,
                                   tuple(cnn_fc_dims), cnn_activation)
            memory_in += num_cameras * encoder.output_dim
        elif not memory_obs:
            raise ValueError(f"student ({obs_set}): perception 'elevation' needs memory_obs (the groups the memory "
                             "reads)")
        memory_block = make_memory(memory, memory_in, memory_hidden_dim, memory_num_layers)
        # Plain attributes may be set before nn.Module.__init__; the parent reads them via the overrides below.
        self._groups_1d, self._dims_1d = groups_1d, dims_1d
        self._latent_dim = int(memory_block.output_dim) + sum(d for g, d in zip(groups_1d, dims_1d) if g in head_obs)
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization,
                         distribution_cfg=distribution_cfg)
        self.image_group = image_group
        self.memory_obs = tuple(memory_obs)
        self.head_obs = tuple(g for g in groups_1d if g in head_obs)  # in the obs set's order, like the latent size
        self.encoder = encoder
        self.memory = memory_block
        self.reuse_features = reuse_features
        self.feature_cache = FrameFeatureCache()
        self.reconstruct = reconstruct
        self.decoder = None
        if reconstruct is not None:
            from sim.layout import GROUPS

            self.decoder = MLP(int(memory_block.output_dim), GROUPS[reconstruct].size, [128], activation)
        self._belief: tuple[torch.Tensor, torch.Tensor] | None = None

    # --- rsl_rl model protocol ---------------------------------------------------------------------------------------

    def get_latent(self, obs: TensorDict, masks: torch.Tensor | None = None,
                   hidden_state: HiddenState = None) -> torch.Tensor:
        flat = self.obs_normalizer(torch.cat([obs[g] for g in self.obs_groups], dim=-1))
        parts = dict(zip(self.obs_groups, torch.split(flat, self._dims_1d, dim=-1)))
        features = [] if self.encoder is None else [self._encode(obs[self.image_group], masks)]
        memory_in = torch.cat([*features, *(parts[g] for g in self.memory_obs)], dim=-1)
        memory_out = self.memory(memory_in, masks, hidden_state)
        if self.decoder is not None and masks is None and torch.is_grad_enabled() and self.reconstruct in obs.keys():
            self._belief = (memory_out, obs[self.reconstruct].flatten(1))  # for reconstruction_loss, right after
        head_in = flat if len(self.head_obs) == len(parts) else torch.cat(
            [flat[..., :0], *(parts[g] for g in self.head_obs)], dim=-1)
        if masks is not None:  # batch mode: the memory returns unpadded steps, so unpad the head's other inputs too
            head_in = unpad_trajectories(head_in, masks)
        return torch.cat([memory_out, head_in], dim=-1)

    def reset(self, dones: torch.Tensor | None = None, hidden_state: HiddenState = None) -> None:
        self.memory.reset(dones, hidden_state)

    def reconstruction_loss(self) -> torch.Tensor:
        """Mean squared error of the decoder's prediction of `reconstruct` at the last step-mode forward with grad."""
        if self._belief is None:
            raise RuntimeError(f"student: no forward with gradients and {self.reconstruct!r} in the observations yet")
        memory_out, target = self._belief
        self._belief = None
        return (self.decoder(memory_out) - target).square().mean()

    def get_hidden_state(self) -> HiddenState:
        return self.memory.hidden_state

    def detach_hidden_state(self, dones: torch.Tensor | None = None) -> None:
        self.memory.detach_hidden_state(dones)
        if dones is None and torch.is_grad_enabled():  # a truncated-BPTT window ends: its graph is about to be freed
            self.feature_cache.clear()

    def as_jit(self) -> nn.Module:
        raise NotImplementedError("TorchScript export of StudentModel is not provided; save its state_dict instead")

    def as_onnx(self) -> nn.Module:
        raise NotImplementedError("ONNX export of StudentModel is not provided; save its state_dict instead")

    # --- internals ---------------------------------------------------------------------------------------------------

    def _encode(self, images: torch.Tensor, masks: torch.Tensor | None) -> torch.Tensor:
        """Camera features, flattened: step mode (N, C*F); batch mode (T, B, C*F) over padded trajectories."""
        if masks is not None:
            return encode_trajectories(self.encoder, images, masks, self.reuse_features).flatten(-2)
        if self.reuse_features:
            return self.feature_cache.encode(self.encoder, images).flatten(1)
        return self.encoder(images.flatten(0, 1)).view(images.shape[0], -1)

    def _split_groups(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str,
                      with_images: bool) -> tuple[list[str], list[int], str | None]:
        groups_1d, dims_1d, images = [], [], []
        for g in obs_groups[obs_set]:
            shape = obs[g].shape
            if len(shape) == 4:
                images.append(g)
            elif len(shape) == 2:
                groups_1d.append(g)
                dims_1d.append(int(shape[-1]))
            else:
                raise ValueError(f"student ({obs_set}): group {g!r} has shape {tuple(shape)}; expected (N, D) or "
                                 "(N, cameras, H, W)")
        if with_images and len(images) != 1:
            raise ValueError(f"student ({obs_set}): needs exactly one image group (N, cameras, H, W), got {images}")
        if not with_images and images:
            raise ValueError(f"student ({obs_set}): perception 'elevation' reads no image group, got {images}")
        if not groups_1d:
            raise ValueError(f"student ({obs_set}): needs at least one flat group (proprioception)")
        return groups_1d, dims_1d, images[0] if images else None

    def _get_obs_dim(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> tuple[list[str], int]:
        return list(self._groups_1d), sum(self._dims_1d)

    def _get_latent_dim(self) -> int:
        return self._latent_dim
