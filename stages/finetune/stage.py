"""RL fine-tuning of a student (foundation or already fine-tuned): critic warm-up, then PPO.

Phase 1 trains only the fresh critic with the actor frozen (`stages.rl_config.critic_warmup`), so PPO's first
advantages are not noise that would wreck the distilled policy; phase 2 is PPO at a fixed learning rate 10x below
expert training, from a small initial std (the loaded std is dropped). Iterations count across both phases; the
checkpoint's infos carry the phase, so a resumed run knows where it is.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from stages.artifacts import POLICY_FILE, policy_env_spec, write_policy_artifact
from stages.base import InputArtifact, Stage, StageContext, StageOutput
from stages.finetune.config import FinetuneConfig
from stages.models_io import (check_layout, load_checkpoint, load_student_weights, policy_infos, read_student_start,
                               student_start)
from stages.rl_config import critic_warmup, finetune_cfg, hold
from stages.training import physics, policy_device, recent_means, resume, run_iterations, stage_threads

WARMUP, PPO = "critic_warmup", "ppo"


def stored_phase(checkpoint: Path) -> str | None:
    return (load_checkpoint(checkpoint).get("infos") or {}).get("phase") if checkpoint.exists() else None


@dataclass
class Setup:
    start: InputArtifact
    env: Any
    runner: Any
    train_cfg: dict
    settings: Any
    infos: dict
    checkpoint: Path
    phase: str | None
    curves: list[dict]


def freeze(actor: torch.nn.Module, parts: tuple[str, ...]) -> None:
    """Keep the named top-level modules of the student as they are: no gradient steps, no normalizer updates."""
    for name in parts:
        module = getattr(actor, name, None)
        if not isinstance(module, torch.nn.Module):
            raise ValueError(f"finetune: frozen: the student has no module {name!r}")
        hold(module)


class FinetuneStage(Stage):
    kind = "finetune"
    Config = FinetuneConfig

    def prepare(self, ctx: StageContext) -> "Setup":
        """Env and PPO runner with the start student loaded (or the stage's own checkpoint resumed)."""
        from rsl_rl.runners import OnPolicyRunner

        from sim.env import ParkourEnv

        cfg: FinetuneConfig = self.config
        start = student_start(ctx.inputs, "finetune")
        start_ckpt, start_info, start_path = read_student_start(start, "finetune", POLICY_FILE)
        torch.manual_seed(cfg.seed)
        env = ParkourEnv(stage_threads(cfg.env_config(student_obs=tuple(start_info["obs_groups"])), ctx))
        obs = env.get_observations()
        check_layout(start_info, obs, f"finetune: inputs.start {start.ref} ({start_path})", env.actuation)

        settings = cfg.settings()
        train_cfg = finetune_cfg(settings, start_model_cfg=start_info["model_cfg"])
        runner = OnPolicyRunner(env, train_cfg, log_dir=None, device=policy_device(env))
        alg = runner.alg
        checkpoint = ctx.checkpoint_path()
        phase = stored_phase(checkpoint)
        curves = resume(runner, checkpoint, env)
        actor = getattr(alg, "_raw_actor", alg.actor)
        if phase is None:  # fresh start: the student's weights exactly, with the fine-tuning init std
            load_student_weights(actor, start_ckpt, source=start_path)
        freeze(actor, cfg.frozen)  # not in the checkpoint: applied on every start, resumes included
        if settings.anchor_pull:  # the start student's weights, also when resuming
            anchor = copy.deepcopy(actor)
            load_student_weights(anchor, start_ckpt, source=start_path)
            alg.set_anchor(anchor)
        infos = policy_infos("student", train_cfg["actor"], train_cfg["obs_groups"]["actor"], obs, tuple(cfg.terrains),
                             actuation=env.actuation)
        return Setup(start, env, runner, train_cfg, settings, infos, checkpoint, phase, curves)

    def run(self, ctx: StageContext) -> StageOutput:
        cfg: FinetuneConfig = self.config
        s = self.prepare(ctx)
        env, runner, alg, infos, curves = s.env, s.runner, s.runner.alg, s.infos, s.curves
        ctx.log_params({"terrains": ",".join(f"{k}:{v}" for k, v in cfg.terrains.items()), "start": s.start.ref,
                        "num_envs": cfg.num_envs, "critic_warmup_iterations": cfg.critic_warmup_iterations,
                        "iterations": cfg.iterations, "learning_rate": cfg.learning_rate, "init_std": cfg.init_std,
                        "frozen": ",".join(cfg.frozen) or "-"})

        warmup = cfg.critic_warmup_iterations
        common = dict(checkpoint_every=cfg.checkpoint_every)
        if s.phase != PPO and warmup > 0:
            with critic_warmup(alg, s.settings.warmup_learning_rate, s.settings.warmup_num_learning_epochs):
                curves = run_iterations(runner, env, warmup, ctx, s.checkpoint, curves, phase=WARMUP,
                                        extra_infos={**infos, "phase": WARMUP}, **common)
        total = warmup + cfg.iterations
        curves = run_iterations(runner, env, total, ctx, s.checkpoint, curves, phase=PPO,
                                extra_infos={**infos, "phase": PPO}, **common)

        out = Path(ctx.output_dir)
        write_policy_artifact(out, runner, {**infos, "phase": PPO if cfg.iterations else WARMUP}, curves,
                              {"stage": cfg.model_dump(mode="json"), "runner": s.train_cfg})
        return StageOutput(kind="finetuned", path=out, terrains=tuple(cfg.terrains), env_spec=policy_env_spec(infos),
                           metrics=self._metrics(curves, cfg.success_window),
                           metadata={"parents": [s.start.ref], **physics(env)})

    @staticmethod
    def _metrics(curves: list[dict], window: int) -> dict[str, float]:
        ppo = [r for r in curves if r.get("phase") == PPO]
        metrics = recent_means(ppo, "success", window)
        metrics.update({f"final_{k}": v for k, v in recent_means(ppo, "mean_step_reward", window).items()})
        return metrics
