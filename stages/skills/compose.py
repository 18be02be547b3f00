"""A high-level student policy driving a frozen low level: what the hierarchical and the VAE baselines share.

`LowLevelEnv` is the env as the high level sees it: its actions go through the low level (the chosen expert, or
the VAE's decoder) to joint actions, so rsl_rl's `Distillation` and `PPO` train the high level unchanged.
`ComposedPolicy` is the artifact's model: high level and low level in one rsl_rl-style module that maps observations
to joint actions, so the evaluation, the report and the export load it as they load a student (its
`infos["policy"]` has kind "student" and names this class).

`train_high_level` runs the phases: the optional pre-training (DAgger towards the labels of a `teacher` model on
the experts' terrains, in `pretrain.pt`), then an optional critic warm-up and PPO on the `terrains` mix (in the
stage's checkpoint, whose curves carry the pre-training's rows before PPO's: one budget, one x axis).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.utils import resolve_class

from stages.artifacts import POLICY_FILE, write_curves
from stages.skills.config import HighLevelConfig
from stages.models_io import check_layout, load_checkpoint, load_student_weights, policy_infos
from stages.rl_config import (DistillSettings, FinetuneSettings, critic_warmup, distill_cfg, finetune_cfg,
                              student_obs)
from stages.teacher import ExpertCheckpoint
from stages.training import recent_means, resume, run_iterations, save_atomic, stage_threads

COMPOSED_CLASS = "stages.skills.compose:ComposedPolicy"
PRETRAIN, WARMUP, PPO = "pretrain", "critic_warmup", "ppo"


class ComposedPolicy(nn.Module):
    """Observations -> joint actions: the high level's deterministic output fed to the frozen low level."""

    is_recurrent: bool = True
    distribution = None  # the joint actions are a deterministic function of the high level's mode

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 high: dict[str, Any], high_obs: list[str], high_dim: int, low: dict[str, Any]) -> None:
        super().__init__()
        cls, cfg = resolve_class(dict(high))
        self.high = cls(obs, {"actor": list(high_obs)}, "actor", high_dim, **cfg)
        cls, cfg = resolve_class(dict(low))
        self.low = cls(obs, **cfg)
        self.obs_groups = list(obs_groups[obs_set])
        self.low_layout = {g: int(obs[g].shape[-1]) for g in self.low.obs_groups}  # for the export's inputs

    def forward(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: Any = None,
                stochastic_output: bool = False) -> torch.Tensor:
        return self.low(obs, self.high(obs))

    def reset(self, dones: torch.Tensor | None = None, hidden_state: Any = None) -> None:
        self.high.reset(dones, hidden_state)

    def get_hidden_state(self) -> Any:
        return self.high.get_hidden_state()


def composed_cfg(high: dict[str, Any], high_obs: list[str], high_dim: int, low: dict[str, Any]) -> dict[str, Any]:
    return {"class_name": COMPOSED_CLASS, "high": dict(high), "high_obs": list(high_obs), "high_dim": int(high_dim),
            "low": dict(low)}


class LowLevelEnv:
    """A `ParkourEnv` whose actions are the low level's inputs; everything else is the wrapped env's."""

    def __init__(self, env, low: nn.Module) -> None:
        self.env, self.low = env, low.eval()
        self.num_actions = int(low.input_dim)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def step(self, actions: torch.Tensor):
        with torch.no_grad():
            joint = self.low(self.env.get_observations(), actions)
        return self.env.step(joint)


@dataclass
class LowLevel:
    """How a stage's low level is built (its rsl_rl-style cfg, plus the weights to load) and pre-trained towards."""

    cfg: dict[str, Any]  # class_name + kwargs; the class takes (obs, **kwargs) and has `input_dim`, `obs_groups`
    state_dict: dict[str, torch.Tensor]
    teacher_class: str  # a `stages.teacher.MultiExpertTeacher` subclass giving the pre-training labels
    teacher_kwargs: dict[str, Any]
    teacher_state: dict[str, torch.Tensor]
    distribution: Callable[[float, bool], dict[str, Any]]  # (init_std, learn_std) -> the high level's distribution
    loss: Callable[[int], Callable] | None = None  # (high_dim) -> the pre-training loss; None: mean squared error

    def build(self, obs: TensorDict) -> nn.Module:
        cls, kwargs = resolve_class(dict(self.cfg))
        low = cls(obs, **kwargs)
        low.load_state_dict(self.state_dict, strict=True)
        for p in low.parameters():
            p.requires_grad_(False)
        return low


def make_env(ctx, cfg: HighLevelConfig, terrains: dict[str, float], experts: list[ExpertCheckpoint], inputs,
             low: LowLevel):
    from sim.env import ParkourEnv

    env = ParkourEnv(stage_threads(cfg.env_config(terrains, tuple(g for e in experts for g in e.spec["obs_groups"])),
                                   ctx))
    obs = env.get_observations()
    for a, e in zip(inputs, experts):
        check_layout(e.spec, obs, f"{a.ref} ({Path(a.path) / POLICY_FILE})", env.actuation)
    return env, LowLevelEnv(env, low.build(obs))


def pretrain(ctx, cfg: HighLevelConfig, terrains: dict[str, float], experts, inputs, low: LowLevel,
             curves: list[dict]) -> tuple[dict[str, torch.Tensor], list[dict]]:
    """DAgger in the distillation setup with the teacher's labels; the student's state dict and the curves."""
    from rsl_rl.runners import DistillationRunner

    from stages.experts import deterministic_envs

    torch.manual_seed(cfg.seed)
    env, wrapped = make_env(ctx, cfg, terrains, experts, inputs, low)
    settings: DistillSettings = cfg.distill
    train_cfg = distill_cfg(settings, cfg.student, [e.spec for e in experts], list(env.world.terrain_names))
    train_cfg["student"]["distribution_cfg"] = low.distribution(settings.action_noise_std, False)
    train_cfg["teacher"] = {**train_cfg["teacher"], "class_name": low.teacher_class, **low.teacher_kwargs}
    runner = DistillationRunner(wrapped, train_cfg, log_dir=None)
    alg = runner.alg
    alg.deterministic_envs = deterministic_envs(cfg, env.num_envs)
    if low.loss is not None:
        alg.loss_fn = low.loss(wrapped.num_actions)
    path = Path(ctx.workdir) / f"{PRETRAIN}.pt"
    curves = resume(runner, path, env) or curves
    alg._raw_teacher.load_state_dict(low.teacher_state, strict=True)  # the experts' files are the truth
    alg.teacher_loaded = True
    curves = run_iterations(runner, wrapped, cfg.pretrain_iterations, ctx, path, curves, phase=PRETRAIN,
                            checkpoint_every=cfg.checkpoint_every)
    return alg._raw_student.state_dict(), curves


def ppo_train_cfg(cfg: HighLevelConfig, low: LowLevel) -> dict[str, Any]:
    settings = FinetuneSettings(ppo=cfg.ppo, warmup_iterations=cfg.critic_warmup_iterations,
                                warmup_learning_rate=cfg.warmup_learning_rate)
    train_cfg = finetune_cfg(settings, cfg.student)
    train_cfg["actor"]["distribution_cfg"] = low.distribution(cfg.ppo.init_std, True)
    return train_cfg


def train_high_level(ctx, cfg: HighLevelConfig, experts: list[ExpertCheckpoint], inputs, low: LowLevel,
                     pretrain_terrains: dict[str, float], curves: list[dict] | None = None) -> dict[str, Any]:
    """Pre-training (if configured), critic warm-up and PPO; returns what `write_composed` needs."""
    from rsl_rl.runners import OnPolicyRunner

    curves = list(curves or [])
    checkpoint = ctx.checkpoint_path()
    stored = (load_checkpoint(checkpoint).get("infos") or {}).get("phase") if checkpoint.exists() else None
    start = None
    if cfg.pretrain and stored is None:
        start, curves = pretrain(ctx, cfg, pretrain_terrains, experts, inputs, low, curves)
    torch.manual_seed(cfg.seed)
    env, wrapped = make_env(ctx, cfg, cfg.terrains, experts, inputs, low)
    train_cfg = ppo_train_cfg(cfg, low)
    runner = OnPolicyRunner(wrapped, train_cfg, log_dir=None)
    alg = runner.alg
    curves = resume(runner, checkpoint, env) or curves
    actor = getattr(alg, "_raw_actor", alg.actor)
    if start is not None:  # fresh PPO from the pre-trained high level, with PPO's own initial std
        load_student_weights(actor, {"student_state_dict": start}, source="pre-training")
    common = dict(checkpoint_every=cfg.checkpoint_every)
    warmup = cfg.critic_warmup_iterations
    if stored != PPO and warmup > 0:
        with critic_warmup(alg, cfg.warmup_learning_rate):
            curves = run_iterations(runner, wrapped, warmup, ctx, checkpoint, curves, phase=WARMUP,
                                    extra_infos={"phase": WARMUP}, **common)
    curves = run_iterations(runner, wrapped, warmup + cfg.iterations, ctx, checkpoint, curves, phase=PPO,
                            extra_infos={"phase": PPO}, **common)
    return {"env": env, "low": wrapped.low, "actor": actor, "train_cfg": train_cfg, "curves": curves}


def write_composed(out: Path, cfg: HighLevelConfig, trained: dict[str, Any], low: LowLevel,
                   extra_config: dict[str, Any] | None = None) -> dict[str, Any]:
    """policy.pt (the composed model's weights, loadable by `stages.policy.read_policy`), curves.csv and
    config.json; returns the policy infos."""
    import json

    env, actor, train_cfg, curves = trained["env"], trained["actor"], trained["train_cfg"], trained["curves"]
    obs = env.get_observations()
    high_obs = student_obs(train_cfg["actor"])
    model_cfg = composed_cfg(train_cfg["actor"], high_obs, int(trained["low"].input_dim), low.cfg)
    groups = list(dict.fromkeys(high_obs + list(trained["low"].obs_groups)))
    composed = ComposedPolicy(obs, {"actor": groups}, "actor", 12,
                              **{k: v for k, v in model_cfg.items() if k != "class_name"})
    composed.high.load_state_dict(actor.state_dict(), strict=True)
    composed.low.load_state_dict(trained["low"].state_dict(), strict=True)
    infos = policy_infos("student", model_cfg, groups, obs, tuple(cfg.terrains), actuation=env.actuation)
    out.mkdir(parents=True, exist_ok=True)
    save_atomic({"actor_state_dict": composed.state_dict(), "iter": len(curves),
                 "infos": {"curves": curves, **infos, "phase": PPO}}, out / POLICY_FILE)
    write_curves(curves, out / "curves.csv")
    (out / "config.json").write_text(json.dumps({"stage": cfg.model_dump(mode="json"), "runner": train_cfg,
                                                 **(extra_config or {})}, indent=2, default=str))
    return infos


def metrics(curves: list[dict], window: int) -> dict[str, float]:
    ppo = [r for r in curves if r.get("phase") == PPO]
    out = recent_means(ppo, "success", window)
    pre = [r for r in curves if r.get("phase") == PRETRAIN]
    if pre:
        out["pretrain_loss"] = float(pre[-1].get("loss_behavior", float("nan")))
    return out
