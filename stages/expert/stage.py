"""Expert skill training: PPO with elevation-map perception and symmetry augmentation on one terrain (or a mix)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from stages.artifacts import POLICY_FILE, policy_env_spec, write_policy_artifact
from stages.base import InputArtifact, Stage, StageContext, StageOutput
from stages.rollout import success_rate
from stages.expert.config import ExpertConfig
from stages.models_io import check_layout, load_checkpoint, policy_infos, read_policy_infos, widen_inputs
from stages.rl_config import expert_ppo_cfg
from stages.training import physics, policy_device, resume, run_iterations, stage_threads


class ExpertStage(Stage):
    kind = "expert"
    Config = ExpertConfig

    def run(self, ctx: StageContext) -> StageOutput:
        from rsl_rl.runners import OnPolicyRunner

        from sim.env import ParkourEnv

        cfg: ExpertConfig = self.config
        torch.manual_seed(cfg.seed)
        env = ParkourEnv(stage_threads(cfg.env_config(), ctx))
        train_cfg = expert_ppo_cfg(cfg.ppo, cfg.actor_obs)
        runner = OnPolicyRunner(env, train_cfg, log_dir=None, device=policy_device(env))
        obs = env.get_observations()
        infos = policy_infos("expert", train_cfg["actor"], cfg.actor_obs, obs, tuple(cfg.terrains),
                             actuation=env.actuation)
        ctx.log_params({"terrains": ",".join(cfg.terrains), "num_envs": cfg.num_envs, "iterations": cfg.iterations,
                        **{f"ppo.{k}": v for k, v in cfg.ppo.model_dump().items()}})

        checkpoint = ctx.checkpoint_path()
        curves = resume(runner, checkpoint, env)
        if not curves and (start := ctx.inputs.get("init_from")) is not None:  # the paper starts low wall from climb
            self._init_from(runner, start, obs, env.actuation, cfg.init_from_std, cfg.actor_obs)
        curves = run_iterations(runner, env, cfg.iterations, ctx, checkpoint, curves,
                                checkpoint_every=cfg.checkpoint_every, extra_infos=infos)

        out = Path(ctx.output_dir)
        write_policy_artifact(out, runner, infos, curves, {"stage": cfg.model_dump(mode="json"), "runner": train_cfg})
        metrics = self._final_success(runner, env, cfg)
        return StageOutput(kind="expert", path=out, terrains=tuple(cfg.terrains),
                           env_spec=policy_env_spec(infos), metrics=metrics, metadata=physics(env))

    @staticmethod
    def _init_from(runner, start: InputArtifact, obs, actuation: dict, std: float | None,
                   actor_obs: tuple[str, ...]) -> None:
        path = Path(start.path) / POLICY_FILE
        ckpt = load_checkpoint(path)
        info = read_policy_infos(ckpt, path, "expert")
        check_layout(info, obs, f"init_from {start.ref}", actuation)
        if list(info["obs_groups"]) != list(actor_obs):  # more groups: their input weights start at zero
            ckpt = {**ckpt, "actor_state_dict": widen_inputs(ckpt["actor_state_dict"], info["obs_groups"], actor_obs,
                                                             obs, f"init_from {start.ref}")}
        # a policy-only checkpoint (`registry pack --policy-only`) has no critic: this one then starts fresh
        with_critic = "critic_state_dict" in ckpt
        for part, field in (("actor", "actor_hidden_dims"), ("critic", "critic_hidden_dims"))[:1 + with_critic]:
            _same_shapes(ckpt[f"{part}_state_dict"], getattr(runner.alg, part).state_dict(),
                         f"init_from {start.ref} ({path}): its {part}", f"ppo.{field}")
        runner.alg.load(ckpt, {"actor": True, "critic": with_critic}, strict=True)
        if std is not None:
            dist = runner.alg.get_policy().distribution
            with torch.no_grad():  # scalar std parameterisation (rsl_rl's default GaussianDistribution)
                dist.std_param.fill_(std)

    @staticmethod
    def _final_success(runner, env, cfg: ExpertConfig) -> dict[str, float]:
        """Success per difficulty row with the deterministic policy: the curriculum's view of the expert."""
        if cfg.eval_episodes == 0:
            return {}
        from stages.policy import LoadedPolicy

        policy = LoadedPolicy(runner.get_inference_policy(), None, device=runner.device)
        metrics = {}
        env.curriculum.enabled = False
        for row in range(env.world.num_rows):
            env.set_rows(row)
            rate, _ = success_rate(policy, env, cfg.eval_episodes)
            metrics[f"success_row{row}"] = rate
        metrics["success"] = float(np.mean(list(metrics.values())))
        return metrics


def _same_shapes(theirs: dict, ours: dict, what: str, field: str) -> None:
    """One line naming the first tensor whose shape differs (torch's load lists every one of them)."""
    for name, tensor in ours.items():
        if name in theirs and theirs[name].shape != tensor.shape:
            raise ValueError(f"{what} has {name} of shape {tuple(theirs[name].shape)}, this stage builds "
                             f"{tuple(tensor.shape)}: set {field} to the start's")
