"""Multi-expert DAgger (the paper's distillation): a depth student imitates each env's terrain expert.

The world holds all the experts' terrains; each step the student acts with Gaussian noise of fixed sigma and the
multi-expert teacher (`stages.teacher`) labels every env with its own terrain's expert. rsl_rl's `Distillation`
(through `MultiExpertDistillation`, which also reports the imitation error per terrain) runs in the shared
`stages.training.run_iterations` loop: its `compute_returns` is a no-op, so the on-policy loop fits unchanged.
"""

from __future__ import annotations

from pathlib import Path

import torch

from stages.artifacts import POLICY_FILE, policy_env_spec, write_policy_artifact
from stages.base import Stage, StageContext, StageOutput
from stages.distill.bc import behaviour_clone, open_dataset
from stages.distill.config import DistillConfig
from stages.experts import deterministic_envs, expert_inputs, read_experts, teacher_ranges, world_terrains
from stages.models_io import (check_layout, load_student_weights, policy_infos, read_student_start,
                               student_start)
from stages.rl_config import distill_cfg, student_env_obs
from stages.teacher import load_teacher
from stages.training import physics, policy_device, recent_means, resume, run_iterations, stage_threads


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
        bc_groups = student_env_obs(train_cfg["student"])
        dataset = open_dataset(ctx, env, bc_groups, cfg)  # refused here, before any work, if recorded otherwise
        runner = DistillationRunner(env, train_cfg, log_dir=None, device=policy_device(env))
        runner.alg.deterministic_envs = deterministic_envs(cfg, env.num_envs, runner.device)
        infos = policy_infos("student", train_cfg["student"], train_cfg["obs_groups"]["student"], obs, tuple(terrains),
                             actuation=env.actuation)
        ctx.log_params({"terrains": ",".join(terrains), "experts": ",".join(e.name for e in experts),
                        "num_envs": cfg.num_envs, "iterations": cfg.iterations,
                        "action_noise_std": cfg.action_noise_std, "deterministic_fraction": cfg.deterministic_fraction,
                        "start": start.ref if start else "", "dataset": dataset[0].ref if dataset else "",
                        **{f"distill.{k}": v for k, v in cfg.distill.model_dump().items()}})

        checkpoint = ctx.checkpoint_path()
        fresh = not checkpoint.exists()
        curves = resume(runner, checkpoint, env)
        if start is not None and fresh:  # the start student's weights exactly, with this run's noise std
            load_student_weights(getattr(runner.alg, "_raw_student", runner.alg.student), start_ckpt,
                                 source=start_path)
        load_teacher(runner.alg, experts)  # the experts' files are the truth, resumed or not
        if dataset is not None:  # behaviour cloning on the recorded roll-outs first; DAgger then fixes its own states
            curves = behaviour_clone(runner, env, dataset[1], bc_groups, cfg, ctx, checkpoint, curves, infos)
        curves = run_iterations(runner, env, cfg.iterations, ctx, checkpoint, curves, phase="distill",
                                checkpoint_every=cfg.checkpoint_every, extra_infos=infos)

        out = Path(ctx.output_dir)
        write_policy_artifact(out, runner, infos, curves,
                              {"stage": cfg.model_dump(mode="json"), "runner": train_cfg, "terrains": terrains})
        return StageOutput(kind="foundation", path=out, terrains=tuple(terrains), env_spec=policy_env_spec(infos),
                           metrics=self._metrics(curves, cfg.success_window),
                           metadata={"parents": [a.ref for a in inputs] + ([start.ref] if start else [])
                                     + ([dataset[0].ref] if dataset else []),
                                     **physics(env)})

    @staticmethod
    def _metrics(curves: list[dict], window: int) -> dict[str, float]:
        last = curves[-1] if curves else {}
        metrics = {"imitation_loss": float(last.get("loss_behavior", float("nan")))}
        metrics.update({k.replace("loss_imitation/", "imitation_loss_"): v for k, v in last.items()
                        if k.startswith("loss_imitation/")})
        metrics.update(recent_means(curves, "success", window))
        if bc := [r for r in curves if r.get("phase") == "bc" and "bc_loss_end" in r]:
            metrics["bc_imitation_loss"] = float(bc[-1]["bc_loss_end"])
        return metrics
