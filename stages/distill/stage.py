"""Multi-expert DAgger (the paper's distillation): a depth student imitates each env's terrain expert.

The world holds all the experts' terrains; each step the student acts with Gaussian noise of fixed sigma and the
multi-expert teacher (`stages.teacher`) labels every env with its own terrain's expert. rsl_rl's `Distillation`
(through `MultiExpertDistillation`, which also reports the imitation error per terrain) runs in the shared
`stages.training.run_iterations` loop: its `compute_returns` is a no-op, so the on-policy loop fits unchanged.
"""

from __future__ import annotations

from pathlib import Path

import torch

from stages.artifacts import POLICY_FILE, policy_env_spec, trained_on, write_policy_artifact
from stages.base import InputArtifact, Stage, StageContext, StageOutput
from stages.distill.config import DistillConfig
from stages.models_io import (check_layout, load_student_weights, policy_infos, read_student_start,
                               student_start)
from stages.rl_config import distill_cfg, student_env_obs
from stages.teacher import ExpertCheckpoint, load_teacher, read_expert
from stages.training import physics, policy_device, recent_means, resume, run_iterations, stage_threads


def expert_inputs(ctx: StageContext, stage: str = "distill") -> list[InputArtifact]:
    experts = ctx.inputs.get("experts")
    if experts is None:
        raise ValueError(f"{stage}: input 'experts' is missing (a list of expert artifacts)")
    experts = experts if isinstance(experts, list) else [experts]
    if not experts:
        raise ValueError(f"{stage}: input 'experts' is empty")
    wrong = [f"{e.ref} ({e.kind})" for e in experts if e.kind and e.kind != "expert"]
    if wrong:
        raise ValueError(f"{stage}: inputs.experts must be expert artifacts; got {wrong}")
    return experts


def read_experts(inputs: list[InputArtifact]) -> list[ExpertCheckpoint]:
    # the artifact's ref names the expert (unique even for two versions of one name); its terrains override the file's
    return [read_expert(Path(a.path) / POLICY_FILE, name=a.ref, terrains=list(a.terrains) or None) for a in inputs]


def world_terrains(cfg: DistillConfig, experts: list[ExpertCheckpoint]) -> dict[str, float]:
    """The configured mix, or every expert terrain at equal fractions; refuses a terrain no expert covers."""
    covered = list(dict.fromkeys(t for e in experts for t in e.spec["terrains"]))
    terrains = dict(cfg.terrains) if cfg.terrains is not None else {t: 1.0 for t in covered}
    orphans = [t for t in terrains if t not in covered]
    if orphans:
        raise ValueError(f"distill: config.terrains {orphans} have no expert; the experts "
                         f"{[e.name for e in experts]} cover {covered}")
    return terrains


def teacher_ranges(cfg: DistillConfig, inputs: list[InputArtifact], experts: list[ExpertCheckpoint],
                   terrains: dict[str, float]) -> DistillConfig:
    """The config with each terrain the pipeline gives no difficulty range (no `env.difficulty_ranges` entry and no
    `env.difficulty_range`) on the range its expert trained it on (the expert's config.json): the student learns a
    skill on the rows where its teacher has it, and a pipeline need not repeat every expert's range."""
    if "difficulty_range" in cfg.env:
        return cfg
    ranges = dict(cfg.env.get("difficulty_ranges") or {})
    for a, e in zip(inputs, experts):
        trained = trained_on(Path(a.path))
        for t in e.spec["terrains"]:
            if t in terrains and t in trained:
                ranges.setdefault(t, list(trained[t]))
    if not ranges:
        return cfg
    return cfg.model_copy(update={"env": {**cfg.env, "difficulty_ranges": ranges}})


def deterministic_envs(cfg: DistillConfig, num_envs: int, device: str = "cpu") -> torch.Tensor | None:
    """A fixed, seeded share of the envs that act without noise (None for none), the same on every device."""
    k = round(cfg.deterministic_fraction * num_envs)
    if k == 0:
        return None
    mask = torch.zeros(num_envs, dtype=torch.bool)
    mask[torch.randperm(num_envs, generator=torch.Generator().manual_seed(cfg.seed))[:k]] = True
    return mask.to(device)


class DistillStage(Stage):
    kind = "distill"
    Config = DistillConfig

    def run(self, ctx: StageContext) -> StageOutput:
        from rsl_rl.runners import DistillationRunner

        from sim.env import ParkourEnv

        cfg: DistillConfig = self.config
        inputs = expert_inputs(ctx)
        experts = read_experts(inputs)
        terrains = world_terrains(cfg, experts)
        cfg = teacher_ranges(cfg, inputs, experts, terrains)
        start = student_start(ctx.inputs, "distill", required=False)
        start_ckpt = start_info = None
        if start is not None:
            start_ckpt, start_info, start_path = read_student_start(start, "distill", POLICY_FILE)
        torch.manual_seed(cfg.seed)
        env = ParkourEnv(stage_threads(cfg.env_config(
            terrains, expert_obs=tuple(g for e in experts for g in e.spec["obs_groups"]),
            student_obs=start_info and student_env_obs(start_info["model_cfg"])), ctx))
        obs = env.get_observations()
        for a, e in zip(inputs, experts):  # before building the teacher: name the artifact and its file
            check_layout(e.spec, obs, f"distill: expert {a.ref} ({Path(a.path) / POLICY_FILE})", env.actuation)
        if start is not None:
            check_layout(start_info, obs, f"distill: inputs.start {start.ref} ({start_path})", env.actuation)
        names = list(env.world.terrain_names)
        train_cfg = distill_cfg(cfg.settings(), cfg.student, [e.spec for e in experts], names,
                                start_model_cfg=start_info and start_info["model_cfg"])
        runner = DistillationRunner(env, train_cfg, log_dir=None, device=policy_device(env))
        runner.alg.deterministic_envs = deterministic_envs(cfg, env.num_envs, runner.device)
        infos = policy_infos("student", train_cfg["student"], train_cfg["obs_groups"]["student"], obs, tuple(terrains),
                             actuation=env.actuation)
        ctx.log_params({"terrains": ",".join(terrains), "experts": ",".join(e.name for e in experts),
                        "num_envs": cfg.num_envs, "iterations": cfg.iterations,
                        "action_noise_std": cfg.action_noise_std, "deterministic_fraction": cfg.deterministic_fraction,
                        "start": start.ref if start else "",
                        **{f"distill.{k}": v for k, v in cfg.distill.model_dump().items()}})

        checkpoint = ctx.checkpoint_path()
        fresh = not checkpoint.exists()
        curves = resume(runner, checkpoint, env)
        if start is not None and fresh:  # the start student's weights exactly, with this run's noise std
            load_student_weights(getattr(runner.alg, "_raw_student", runner.alg.student), start_ckpt,
                                 source=start_path)
        load_teacher(runner.alg, experts)  # the experts' files are the truth, resumed or not
        curves = run_iterations(runner, env, cfg.iterations, ctx, checkpoint, curves, phase="distill",
                                checkpoint_every=cfg.checkpoint_every, extra_infos=infos)

        out = Path(ctx.output_dir)
        write_policy_artifact(out, runner, infos, curves,
                              {"stage": cfg.model_dump(mode="json"), "runner": train_cfg, "terrains": terrains})
        return StageOutput(kind="foundation", path=out, terrains=tuple(terrains), env_spec=policy_env_spec(infos),
                           metrics=self._metrics(curves, cfg.success_window),
                           metadata={"parents": [a.ref for a in inputs] + ([start.ref] if start else []),
                                     **physics(env)})

    @staticmethod
    def _metrics(curves: list[dict], window: int) -> dict[str, float]:
        last = curves[-1] if curves else {}
        metrics = {"imitation_loss": float(last.get("loss_behavior", float("nan")))}
        metrics.update({k.replace("loss_imitation/", "imitation_loss_"): v for k, v in last.items()
                        if k.startswith("loss_imitation/")})
        metrics.update(recent_means(curves, "success", window))
        return metrics
