"""The multi-expert teacher: one rsl_rl model that labels each env with the action of its terrain's expert.

rsl_rl's `Distillation` takes a single teacher model; `MultiExpertTeacher` holds K ordinary expert actors (as trained
by rsl_rl's PPO runner, rebuilt from the `infos["policy"]` their checkpoints carry) and dispatches each env by the
`terrain_id` observation group: world terrain index -> terrain name -> the expert trained on it.

Usage (the distill stage): `experts = [read_expert(path, ...) ...]`, `cfg = rl_config.distill_cfg(..., experts=
[e.spec for e in experts], terrain_names=world_terrains)`, build `DistillationRunner(env, cfg)`, then
`load_teacher(runner.alg, experts)`; a resumed run instead loads its own distillation checkpoint (teacher included).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.algorithms import Distillation
from rsl_rl.utils import resolve_class

from stages.models_io import check_layout, load_checkpoint, read_policy_infos


@dataclass(frozen=True)
class ExpertCheckpoint:
    """An expert's spec (plain data, goes into the teacher's cfg) and its actor weights."""

    spec: dict[str, Any]  # name, terrains, model_cfg, obs_groups, obs_layout, layout_hash
    actor_state_dict: dict[str, torch.Tensor]

    @property
    def name(self) -> str:
        return self.spec["name"]


def read_expert(path: str | Path, name: str | None = None,
                terrains: list[str] | tuple[str, ...] | None = None) -> ExpertCheckpoint:
    """Read an expert PPO checkpoint; `name`/`terrains` (e.g. from the registry artifact) override its metadata."""
    ckpt = load_checkpoint(path)
    if "actor_state_dict" not in ckpt:
        raise ValueError(f"{path}: not a PPO checkpoint (no actor_state_dict)")
    info = read_policy_infos(ckpt, path, "expert")
    spec = dict(info, name=name or info.get("name") or Path(path).stem,
                terrains=list(terrains if terrains is not None else info["terrains"]))
    if not spec["terrains"]:
        raise ValueError(f"{path}: expert {spec['name']!r} names no terrains")
    return ExpertCheckpoint(spec, ckpt["actor_state_dict"])


def build_expert_actor(spec: dict[str, Any], obs: TensorDict, available: set[str] | list[str], output_dim: int,
                       who: str) -> nn.Module:
    """An expert's (untrained) feed-forward actor, rebuilt from its spec and checked against the env's layout."""
    what = f"expert {spec['name']!r}"
    lacking = [g for g in spec["obs_groups"] if g not in available]
    if lacking:
        raise ValueError(f"{who}: {what} reads {lacking}, not among the groups {sorted(available)}")
    check_layout(spec, obs, what)
    cls, cfg = resolve_class(spec["model_cfg"])
    actor = cls(obs, {"actor": list(spec["obs_groups"])}, "actor", output_dim, **cfg)
    if getattr(actor, "is_recurrent", False):
        raise ValueError(f"{who}: {what} is recurrent; only feed-forward experts are supported")
    return actor


class MultiExpertTeacher(nn.Module):
    """rsl_rl teacher model (`"stages.teacher:MultiExpertTeacher"`): routes each env to its terrain's expert."""

    is_recurrent: bool = False

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 experts: list[dict[str, Any]], terrain_names: list[str], terrain_group: str = "terrain_id") -> None:
        super().__init__()
        if not experts:
            raise ValueError("multi-expert teacher: no experts given")
        available = set(obs_groups[obs_set])
        if terrain_group not in available:
            raise ValueError(f"multi-expert teacher: obs set {obs_set!r} {sorted(available)} lacks {terrain_group!r}")
        self.terrain_group = terrain_group
        self.terrain_names = list(terrain_names)
        self.expert_names = [e["name"] for e in experts]
        self.output_dim = output_dim
        self.experts = nn.ModuleList()
        self._expert_groups: list[list[str]] = []
        for spec in experts:
            self.experts.append(build_expert_actor(spec, obs, available, output_dim,
                                                   f"multi-expert teacher (obs set {obs_set!r})"))
            self._expert_groups.append(list(spec["obs_groups"]))
        self.register_buffer("terrain_to_expert", self._routing(experts), persistent=False)

    def _routing(self, experts: list[dict[str, Any]]) -> torch.Tensor:
        owner: dict[str, int] = {}
        for k, spec in enumerate(experts):
            for t in spec["terrains"]:
                if t in owner:
                    raise ValueError(f"terrain {t!r} has two experts: {experts[owner[t]]['name']!r} and "
                                     f"{spec['name']!r}")
                owner[t] = k
        orphans = [t for t in self.terrain_names if t not in owner]
        if orphans:
            raise ValueError(f"terrain(s) {orphans} have no expert; the experts cover {sorted(owner)}")
        return torch.tensor([owner[t] for t in self.terrain_names], dtype=torch.long)

    def expert_index(self, obs: TensorDict) -> torch.Tensor:
        """(N,) expert index of every env."""
        ids = obs[self.terrain_group].reshape(-1).round().long()
        bad = (ids < 0) | (ids >= len(self.terrain_names))
        if bool(bad.any()):
            raise ValueError(f"multi-expert teacher: terrain_id {int(ids[bad][0])} outside the world's "
                             f"{len(self.terrain_names)} terrains {self.terrain_names}")
        return self.terrain_to_expert[ids]

    def forward(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: Any = None,
                stochastic_output: bool = False) -> torch.Tensor:
        which = self.expert_index(obs)
        out = obs[self.terrain_group].new_empty(which.shape[0], self.output_dim)
        for k, (expert, groups) in enumerate(zip(self.experts, self._expert_groups)):
            envs = (which == k).nonzero(as_tuple=True)[0]
            if envs.numel():
                out[envs] = expert(obs.select(*groups)[envs])
        return out

    # Feed-forward: the recurrent hooks rsl_rl calls are no-ops; the teacher is never trained.
    def reset(self, dones: torch.Tensor | None = None, hidden_state: Any = None) -> None:
        pass

    def get_hidden_state(self) -> None:
        return None

    def detach_hidden_state(self, dones: torch.Tensor | None = None) -> None:
        pass

    def update_normalization(self, obs: TensorDict) -> None:
        pass


class MultiExpertDistillation(Distillation):
    """rsl_rl's `Distillation`, also reporting the on-policy imitation error per terrain.

    `deterministic_envs` (set by the distill stage) makes some envs act with the student's mean: the states a
    noise-free student reaches (where it is evaluated) get labelled too, not only those its noise leads to.
    During collection it accumulates the squared error between the student's mean action and the teacher's label per
    world terrain; `update()` adds `imitation/<terrain>` entries to its loss dict (the runner logs them as
    `Loss/imitation/<terrain>`).

    `reconstruction_coef` > 0 adds the student's reconstruction loss (`StudentModel.reconstruct`) to each step's
    imitation loss; `behavior` stays the imitation loss alone, `reconstruction` is logged beside it.
    """

    _error_sum: torch.Tensor | None = None
    _error_count: torch.Tensor | None = None
    deterministic_envs: torch.Tensor | None = None  # (num_envs,) bool: these envs act with the student's mean

    def __init__(self, student: nn.Module, *args: Any, reconstruction_coef: float = 0.0, **kwargs: Any) -> None:
        super().__init__(student, *args, **kwargs)
        self.reconstruction_coef = float(reconstruction_coef)
        self._reconstruction: list[float] = []
        if self.reconstruction_coef > 0:
            if getattr(student, "decoder", None) is None:
                raise ValueError("distill.reconstruction_coef > 0 needs a student with a decoder (student.reconstruct)")
            imitation = self.loss_fn

            def loss_fn(actions: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
                # rsl_rl's update calls this right after the student's forward on the same batch
                recon = self._raw_student.reconstruction_loss()
                self._reconstruction.append(recon.item())
                return imitation(actions, labels) + self.reconstruction_coef * recon

            self.loss_fn = loss_fn

    def act(self, obs: TensorDict) -> torch.Tensor:
        actions = super().act(obs)
        if self.deterministic_envs is not None:
            # only the env sees the action; the loss compares the mean with the label either way
            actions = torch.where(self.deterministic_envs[:, None], self._raw_student.output_mean.detach(), actions)
            self.transition.actions = actions
        teacher = self._raw_teacher
        ids = obs[teacher.terrain_group].reshape(-1).round().long()
        error = (self._raw_student.output_mean - self.transition.privileged_actions).square().mean(-1)
        if self._error_sum is None:
            self._error_sum = error.new_zeros(len(teacher.terrain_names))
            self._error_count = error.new_zeros(len(teacher.terrain_names))
        self._error_sum.index_add_(0, ids, error)
        self._error_count.index_add_(0, ids, torch.ones_like(error))
        return actions

    def update(self) -> tuple[dict[str, float], dict[str, float]]:
        losses, stats = super().update()
        if self._reconstruction:  # the same steps' mean: take it back out of rsl_rl's `behavior`
            losses["reconstruction"] = sum(self._reconstruction) / len(self._reconstruction)
            losses["behavior"] -= self.reconstruction_coef * losses["reconstruction"]
            self._reconstruction = []
        if self._error_sum is not None:
            for name, total, count in zip(self._raw_teacher.terrain_names, self._error_sum.tolist(),
                                          self._error_count.tolist()):
                if count:
                    losses[f"imitation/{name}"] = total / count
            self._error_sum = self._error_count = None
        return losses, stats


def teacher_state_dict(experts: list[ExpertCheckpoint]) -> dict[str, torch.Tensor]:
    return {f"experts.{k}.{key}": v for k, e in enumerate(experts) for key, v in e.actor_state_dict.items()}


def load_teacher(alg: Any, experts: list[ExpertCheckpoint]) -> None:
    """Load the experts' actor weights into a `Distillation` algorithm's teacher (sets `alg.teacher_loaded`)."""
    names = [e.name for e in experts]
    teacher = getattr(alg, "_raw_teacher", alg.teacher)
    if names != teacher.expert_names:
        raise ValueError(f"multi-expert teacher built for experts {teacher.expert_names}, given {names}")
    alg.load({"teacher_state_dict": teacher_state_dict(experts)}, {"teacher": True}, strict=True)
