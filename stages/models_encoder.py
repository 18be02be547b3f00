"""The student's depth encoder: one CNN shared by all cameras, and the bookkeeping that runs it only on new frames.

Depth arrives at ~15 Hz while the policy runs at 50 Hz, so most frames repeat from one step to the next. Two places
exploit that, both exact (a frame's features are a pure function of the frame and the weights; a feature reused under
autograd receives the summed gradient of its uses, as if each use had been encoded separately):

- step-by-step calls (rollouts; distillation's replay of the rollout): `FrameFeatureCache` keeps each env's last frames
  and features and re-encodes only the frames that differ. It is rebuilt whenever the encoder's weights change
  (optimizer step, `load_state_dict`), the autograd mode changes, or the model's hidden state is fully detached (the
  end of a truncated-BPTT window, whose graph `backward` frees).
- PPO's recurrent mini-batches (padded trajectories): `encode_trajectories` encodes each run of identical consecutive
  frames once and gathers.

Detecting changes by comparing frames bitwise (~0.2 ms per 1000 frames) needs no contract with the env and stays right
across resets; it only pays off if the env holds a frame (noise included) until the camera renders the next one.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from rsl_rl.modules import MLP
from rsl_rl.utils import resolve_nn_activation

POOL_MODES = ("max", "stride")


class DepthEncoder(nn.Module):
    """Per image: 3 conv layers, each followed by a 2x max-pool (the paper) or themselves of stride 2 (~8x cheaper on
    CPU, same output size), then two fully connected layers."""

    def __init__(self, image_hw: tuple[int, int], channels=(8, 16, 32), kernels=(5, 3, 3), pool: str = "stride",
                 fc_dims=(128, 64), activation: str = "elu"):
        super().__init__()
        if pool not in POOL_MODES:
            raise ValueError(f"student cnn: pool must be one of {POOL_MODES}, got {pool!r}")
        if len(channels) != len(kernels):
            raise ValueError(f"student cnn: {len(channels)} channels but {len(kernels)} kernels")
        if len(fc_dims) < 2:
            raise ValueError(f"student cnn: fc_dims {tuple(fc_dims)} needs at least two layers (hidden..., output)")
        layers: list[nn.Module] = []
        c_in = 1
        for c_out, k in zip(channels, kernels):
            if pool == "max":
                layers += [nn.Conv2d(c_in, c_out, k, padding=k // 2), resolve_nn_activation(activation),
                           nn.MaxPool2d(2, ceil_mode=True)]
            else:
                layers += [nn.Conv2d(c_in, c_out, k, stride=2, padding=k // 2), resolve_nn_activation(activation)]
            c_in = c_out
        layers.append(nn.Flatten())
        self.convs = nn.Sequential(*layers)
        # oneDNN pools ~2x faster on NHWC; the layout changes speed only, not values or state-dict contents.
        self.channels_last = pool == "max"
        if self.channels_last:
            self.convs.to(memory_format=torch.channels_last)
        with torch.no_grad():
            flat_dim = self.convs(torch.zeros(1, 1, *image_hw)).shape[-1]
        self.fc = MLP(flat_dim, fc_dims[-1], list(fc_dims[:-1]), activation, last_activation=activation)
        self.output_dim = int(fc_dims[-1])

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        """(M, H, W) single-channel frames -> (M, output_dim)."""
        x = frames.unsqueeze(1)
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        return self.fc(self.convs(x))


def _differs(a: torch.Tensor, b: torch.Tensor, frame_dims: int = 2) -> torch.Tensor:
    """True where two stacks of frames are not bit-identical (reduces the last `frame_dims` axes).

    Comparing float32 pixel pairs as int64 halves the work; bit equality is exactly the condition under which cached
    features are valid. On CPU, NumPy's `!=` + `any` is ~3x faster than torch's (0.2 vs 0.65 ms for 1024 frames of
    32x48 on one thread)."""
    if a.dtype == torch.float32 and a.shape[-1] % 2 == 0 and a.is_contiguous() and b.is_contiguous():
        a, b = a.view(torch.int64), b.view(torch.int64)
    batch, frame = a.shape[:-frame_dims], a.shape[-frame_dims:].numel()
    if a.device.type == b.device.type == "cpu" and a.shape == b.shape and a.dtype == b.dtype \
            and a.dtype != torch.bfloat16 and a.is_contiguous() and b.is_contiguous() and frame > 0:
        an, bn = a.detach().numpy().reshape(-1, frame), b.detach().numpy().reshape(-1, frame)
        return torch.from_numpy((an != bn).any(axis=1)).view(batch)
    return (a != b).flatten(-frame_dims).amax(-1)


def _weights_key(module: nn.Module) -> tuple:
    # In-place updates (optimizer steps, load_state_dict) bump `_version`; replaced tensors change `data_ptr`.
    return tuple((p.data_ptr(), p._version) for p in module.parameters())


class FrameFeatureCache:
    """Per-env features of the frames last seen, valid for one set of encoder weights and one autograd mode."""

    def __init__(self) -> None:
        self.frames: torch.Tensor | None = None  # (N, C, H, W)
        self.features: torch.Tensor | None = None  # (N, C, F); part of the autograd graph when grad is enabled
        self._key: tuple | None = None
        self.frames_seen = 0  # statistics: frames passed in / frames actually encoded
        self.frames_encoded = 0

    def clear(self) -> None:
        self.frames = self.features = self._key = None

    def encode(self, encoder: nn.Module, images: torch.Tensor) -> torch.Tensor:
        """(N, C, H, W) -> (N, C, F), re-encoding only frames that differ from the cached ones."""
        n, c = images.shape[:2]
        self.frames_seen += n * c
        # Inference tensors cannot be updated outside inference mode (and vice versa); features built with grad carry
        # a graph: so both modes are part of the key.
        key = (_weights_key(encoder), images.shape, images.device, images.dtype, torch.is_inference_mode_enabled(),
               torch.is_grad_enabled())
        if self._key != key:
            self.features = encoder(images.flatten(0, 1)).view(n, c, -1)
            self.frames = images.clone()
            self._key = key
            self.frames_encoded += n * c
            return self.features
        changed = _differs(images, self.frames)  # (N, C)
        m = int(changed.sum())
        if m:
            new = images[changed]
            # out of place: the previous features may still be needed by the graph of earlier steps
            self.features = self.features.index_put((changed,), encoder(new))
            self.frames[changed] = new
            self.frames_encoded += m
        return self.features


def encode_trajectories(encoder: nn.Module, images: torch.Tensor, masks: torch.Tensor | None,
                        reuse: bool = True) -> torch.Tensor:
    """(T, B, C, H, W) padded trajectories -> (T, B, C, F); encodes valid frames only, each repeated run once.

    Padded steps (mask False) receive the features of their trajectory's last valid frame; they are discarded later.
    """
    t, b, c = images.shape[:3]
    todo = torch.ones(t, b, c, dtype=torch.bool, device=images.device)
    if reuse and t > 1:
        todo[1:] = _differs(images[1:], images[:-1])
    if masks is not None:
        todo &= masks.view(t, b, 1).bool()
    features = encoder(images[todo])  # (M, F)
    # Index of the latest encoded frame at or before each step: ids grow with t for a fixed (b, c), so cummax fills
    # forward. Every trajectory's first step is valid and encoded, so no index stays -1.
    ids = torch.full((t, b, c), -1, dtype=torch.long, device=images.device)
    ids[todo] = torch.arange(features.shape[0], device=images.device)
    ids = ids.cummax(dim=0).values
    return features[ids]
