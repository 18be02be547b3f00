"""Record once, learn many times: the experts roll out in the student's env and the roll-outs become a dataset.

The world holds the experts' terrains (as distill's does); each step the multi-expert teacher (`stages.teacher`)
labels every env with its own terrain's expert, the env steps with that label plus optional Gaussian noise, and the
student's observation groups, the labels, the episode ends and the terrain ids go to the dataset
(`stages.dataset`) as one sequence per env every `sequence_length` steps. Physics and depth rendering are
paid once; distill's behaviour cloning (`stages.distill.bc`) then takes as many epochs over it as it likes.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import torch

from stages.artifacts import POLICY_FILE
from stages.base import Stage, StageContext, StageOutput
from stages.experts import expert_inputs, read_experts, teacher_ranges, world_terrains
from stages.models_io import check_layout
from stages.record.config import RecordConfig
from stages.dataset import HEADER_FILE, DatasetWriter, group_spec
from stages.observation_settings import observation_settings
from stages.rl_config import TERRAIN_GROUP
from stages.teacher import MultiExpertTeacher, teacher_state_dict
from stages.training import EpisodeTracker, physics, policy_device, recent_means, stage_threads


def build_teacher(env, obs, experts) -> MultiExpertTeacher:
    """The experts as one teacher over the env's world, their weights loaded (what distill's teacher is)."""
    groups = list(dict.fromkeys(g for e in experts for g in e.spec["obs_groups"])) + [TERRAIN_GROUP]
    teacher = MultiExpertTeacher(obs, {"teacher": groups}, "teacher", env.num_actions, [e.spec for e in experts],
                                 list(env.world.terrain_names))
    teacher.load_state_dict(teacher_state_dict(experts), strict=True)
    return teacher.eval()


class RecordStage(Stage):
    kind = "record"
    Config = RecordConfig

    def run(self, ctx: StageContext) -> StageOutput:
        from sim.env import ParkourEnv

        cfg: RecordConfig = self.config
        inputs = expert_inputs(ctx, "record")
        experts = read_experts(inputs)
        terrains = world_terrains(cfg, experts, "record")
        cfg = teacher_ranges(cfg, inputs, experts, terrains)
        torch.manual_seed(cfg.seed)
        env = ParkourEnv(stage_threads(cfg.env_config(
            terrains, expert_obs=tuple(g for e in experts for g in e.spec["obs_groups"])), ctx))
        obs = env.get_observations()
        for a, e in zip(inputs, experts):
            check_layout(e.spec, obs, f"record: expert {a.ref} ({Path(a.path) / POLICY_FILE})", env.actuation)
        teacher = build_teacher(env, obs, experts).to(policy_device(env))
        groups = {g: group_spec(g, tuple(obs[g].shape[1:]), cfg.depth_dtype, env.cfg.depth_noise.max_depth)
                  for g in cfg.obs_groups}
        meta = {"terrains": list(env.world.terrain_names), "experts": [a.ref for a in inputs],
                "action_noise_std": cfg.action_noise_std, "seed": cfg.seed,
                "observation": observation_settings(env, cfg.obs_groups)}
        # shards go to the work directory first: a crashed recording goes on after its last complete shard
        writer = DatasetWriter(Path(ctx.workdir) / "dataset", groups, cfg.sequence_length, cfg.shard_sequences, meta)
        resumed = writer.resume() // env.num_envs  # chunks already recorded
        ctx.log_params({"terrains": ",".join(terrains), "experts": ",".join(e.name for e in experts),
                        "num_envs": cfg.num_envs, "sequence_length": cfg.sequence_length,
                        "sequences_per_env": cfg.sequences_per_env, "action_noise_std": cfg.action_noise_std})
        rows = self._record(env, teacher, writer, ctx, resumed)
        header = writer.close()
        out = Path(ctx.output_dir)
        for name in [HEADER_FILE] + [s["file"] for s in header["shards"]]:  # not what a crash left half-written
            shutil.move(writer.out / name, out / name)
        metrics = {"sequences": float(header["num_sequences"]),
                   "steps": float(header["num_sequences"] * cfg.sequence_length),
                   **recent_means(rows, "success", len(rows))}
        return StageOutput(kind="dataset", path=out, terrains=tuple(terrains),
                           env_spec={"obs_groups": list(cfg.obs_groups), "observation": meta["observation"]},
                           metrics=metrics, metadata={"parents": [a.ref for a in inputs], **physics(env),
                                                     **({"resumed_at_chunk": resumed} if resumed else {})})

    def _record(self, env, teacher: MultiExpertTeacher, writer: DatasetWriter, ctx: StageContext,
                start: int) -> list[dict]:
        """Chunks `start` .. `sequences_per_env` of `sequence_length` steps of every env; a progress row each. A
        resumed recording starts from a fresh env, as a resumed training does; the chunks already written stay."""
        cfg: RecordConfig = self.config
        noise = torch.Generator().manual_seed(cfg.seed + 7919 * start)  # the action noise's own stream
        tracker = EpisodeTracker(list(env.world.terrain_names))
        rows: list[dict] = []
        torch.set_num_threads(1)  # collection: the simulation's threads own the cores (stages/training.py)
        env.desynchronize()  # episodes at random phases, as in distillation: not every sequence starts at a reset
        obs = env.get_observations().to(policy_device(env))
        for chunk in range(start, cfg.sequences_per_env):
            t0 = time.perf_counter()
            names = [f"obs.{g}" for g in cfg.obs_groups] + ["actions", "dones", "terrain_id"]
            buf: dict[str, list[np.ndarray]] = {k: [] for k in names}
            with torch.inference_mode():
                for _ in range(cfg.sequence_length):
                    labels = teacher(obs)
                    for g in cfg.obs_groups:
                        buf[f"obs.{g}"].append(obs[g].cpu().numpy())
                    buf["terrain_id"].append(obs[TERRAIN_GROUP].reshape(-1).round().cpu().numpy())
                    buf["actions"].append(labels.cpu().numpy())
                    actions = labels + cfg.action_noise_std * torch.randn(labels.shape, generator=noise).to(labels)
                    obs, _, dones, extras = env.step(actions)
                    obs = obs.to(labels.device)
                    buf["dones"].append(dones.reshape(-1).cpu().numpy())
                    tracker.add(extras)
            writer.add({k: np.stack(v, axis=1) for k, v in buf.items()})  # (steps, envs) -> (envs, steps)
            rates = tracker.rates()
            seconds = time.perf_counter() - t0
            row = {"chunk": float(chunk), "steps_per_s": cfg.sequence_length * env.num_envs / seconds,
                   **{f"success_{t}": v for t, v in rates.items()}}
            rows.append(row)
            tracker.clear()
            ctx.log_metrics(row, step=chunk + 1)
            ctx.progress(chunk + 1, cfg.sequences_per_env, steps_per_s=row["steps_per_s"])
        return rows
