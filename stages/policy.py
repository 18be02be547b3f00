"""Load any policy artifact (expert, foundation student, fine-tuned student) into a deterministic callable.

The checkpoint's `infos["policy"]` (stages.models_io.policy_infos) names the model class and its kwargs, the
observation groups it reads and their layout; the actor is rebuilt from them, its weights loaded exactly, and the
layout checked against the env it will run in.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.nn as nn
from tensordict import TensorDict

from sim.layout import CRITIC_OBS
from stages.artifacts import POLICY_FILE
from stages.models_io import check_layout, load_checkpoint, read_policy_infos

ACTOR_SET = "actor"
# model classes that moved after artifacts recorded their path: a registered baseline still loads
MOVED_CLASSES = {"stages.hierarchical.compose:ComposedPolicy": "stages.skills.compose:ComposedPolicy"}


@dataclass
class PolicyArtifact:
    """A policy checkpoint read from an artifact directory (model not built yet: that needs an env's obs)."""

    path: Path
    info: dict[str, Any]
    state_dict: dict[str, torch.Tensor]
    name: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def kind(self) -> str:  # "expert" or "student"
        return self.info["kind"]

    @property
    def obs_groups(self) -> list[str]:
        return list(self.info["obs_groups"])

    def env_obs_groups(self) -> tuple[str, ...]:
        """Groups an evaluation env must produce: the policy's plus the critic's (cheap; keeps env layouts uniform)."""
        return tuple(dict.fromkeys(self.obs_groups + list(CRITIC_OBS)))

    def build(self, obs: TensorDict, what: str = "", actuation: dict | None = None,
              sample_seed: int | None = None, device: str = "cpu") -> "LoadedPolicy":
        """The policy with its weights on `device` (`stages.training.policy_device` of the env it will act in)."""
        from rsl_rl.utils import resolve_class

        what = what or str(self.path)
        check_layout(self.info, obs, what, actuation)
        model_cfg = dict(self.info["model_cfg"])
        model_cfg["class_name"] = MOVED_CLASSES.get(model_cfg["class_name"], model_cfg["class_name"])
        cls, cfg = resolve_class(model_cfg)
        model = cls(obs, {ACTOR_SET: self.obs_groups}, ACTOR_SET, 12, **cfg)
        model.load_state_dict(self.state_dict, strict=True)  # copies the (CPU-loaded) weights onto the device
        model.to(device).eval()
        return LoadedPolicy(model, self, sample_seed, device)


def read_policy(artifact_dir: str | Path, name: str = "") -> PolicyArtifact:
    """Read `policy.pt` of an artifact directory; a clear error for anything that is not a policy."""
    path = Path(artifact_dir) / POLICY_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{artifact_dir}: no {POLICY_FILE}; not a policy artifact directory")
    ckpt = load_checkpoint(path)
    kind = ((ckpt.get("infos") or {}).get("policy") or {}).get("kind", "expert")
    info = read_policy_infos(ckpt, path, kind if kind in ("expert", "student") else "expert")
    # PPO (expert, fine-tuned) saves the actor; distillation saves the student
    state = ckpt.get("actor_state_dict") or ckpt.get("student_state_dict")
    if state is None:
        raise ValueError(f"{path}: neither actor_state_dict nor student_state_dict in the checkpoint")
    return PolicyArtifact(Path(artifact_dir), info, state, name or info.get("name") or Path(artifact_dir).name)


# the physics a policy was trained under, beyond its PD gains: its terminations and its legs' collision model
TRAINED_PHYSICS = ("joint_velocity_termination", "termination_tilt_deg", "leg_capsules")


def stage_env(path: Path) -> dict[str, Any]:
    """The env overrides a policy's stage config recorded (config.json), {} when there is none."""
    try:
        return dict(json.loads((Path(path) / "config.json").read_text())["stage"].get("env") or {})
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def trained_env(artifact_dirs: list[str | Path]) -> dict[str, Any]:
    """EnvConfig overrides for what the policies were trained under, where they all agree: their PD gains (one robot
    per run: mixed gains are refused by check_layout), their terminations (a policy trained without Table 2's
    joint-velocity termination reads 0 % under it), their legs' collision model and their depth cameras' aim
    (refused where they differ)."""
    arts = [read_policy(d) for d in artifact_dirs]
    act = [a.info.get("actuation") or {} for a in arts]
    out = {k: act[0][k] for k in ("pd_stiffness", "pd_damping") if k in act[0]}
    out = out if all(a.get(k) == v for a in act for k, v in out.items()) else {}
    envs = [stage_env(d) for d in artifact_dirs]
    for key in TRAINED_PHYSICS:
        if key in envs[0] and all(e.get(key) == envs[0][key] for e in envs):
            out[key] = envs[0][key]
    # the cameras a depth student was trained with are part of its sensor: no default stands in for them
    aims = {str(d): e.get("camera_pitch_deg") or {} for d, e, a in zip(artifact_dirs, envs, arts)
            if "depth" in a.obs_groups}
    if len({json.dumps(a, sort_keys=True) for a in aims.values()}) > 1:
        raise ValueError(f"the depth students were trained with different env.camera_pitch_deg ({aims}); "
                         "evaluate them apart")
    if any(aims.values()):
        out["camera_pitch_deg"] = next(iter(aims.values()))
    return out


class LoadedPolicy:
    """`policy(obs) -> actions` and `policy.reset(dones)` for recurrent students. Actions are the mean, or with a
    `sample_seed` drawn from the policy's Gaussian by its own generator (evaluation threads share torch's). The
    model runs on `device`; observations go there, actions come back on the CPU, where the env reads them."""

    def __init__(self, model: nn.Module, artifact: PolicyArtifact | None, sample_seed: int | None = None,
                 device: str = "cpu"):
        self.model, self.device = model, torch.device(device)
        self.artifact = artifact
        self.is_recurrent = bool(getattr(model, "is_recurrent", False))
        self.generator = None
        if sample_seed is not None:
            if getattr(model, "distribution", None) is None:
                raise ValueError(f"{artifact.path}: the policy has no action distribution to sample from")
            self.generator = torch.Generator().manual_seed(sample_seed)

    def __call__(self, obs: TensorDict) -> torch.Tensor:
        mean = self.model(obs.to(self.device))
        if self.generator is None:
            return mean.cpu()
        dist = self.model.distribution
        dist.update(mean)
        # drawn on the CPU: the same noise whichever device the model is on
        noise = torch.randn(mean.shape, generator=self.generator).to(self.device)
        return (mean + dist.std * noise).cpu()

    def reset(self, dones: torch.Tensor) -> None:
        if self.is_recurrent:
            self.model.reset(dones.to(self.device))
