"""Watch a policy: one env's first episode on a terrain, rendered frame by frame (`parkour video`).

The env is the evaluation's (one row at the difficulty, `tiles` random tiles, the policy's PD gains and
terminations), so what the video shows is what a success-rate cell counts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class Recording:
    frames: list[np.ndarray] = field(default_factory=list)
    outcome: str = "running"  # success, fell, timeout (far from the target or misaligned), or cut (max_seconds)
    seconds: float = 0.0
    distance: float = float("nan")  # to the target at the end, m
    fps: float = 0.0
    # what a depth student saw: (time s, (cameras, H, W) metres) every `depth_every` s, empty for an expert
    depth: list[tuple[float, np.ndarray]] = field(default_factory=list)


def single_policy_env(artifact_dir: str | Path, terrain: str, difficulty: float, num_envs: int, *, name: str = "",
                      tiles: int = 4, seed: int = 0, overrides: dict[str, Any] | None = None):
    """(artifact, env, policy) for watching one policy outside the evaluate stage (here and in
    scripts/episode_ends.py): the evaluation's env for one terrain (one row at `difficulty`, `tiles` tiles, no
    rewards) under the policy's PD gains and terminations, one MuJoCo thread, `overrides` on top."""
    from sim.env import ParkourEnv
    from stages.evaluate.config import EvaluateConfig
    from stages.policy import read_policy, trained_env

    art = read_policy(artifact_dir, name)
    cfg = EvaluateConfig(terrains=[terrain], difficulty=difficulty, episodes=num_envs, num_envs=num_envs, tiles=tiles,
                         seed=seed, env={**trained_env([artifact_dir]), "nthread": 1, **(overrides or {})})
    env = ParkourEnv(cfg.env_config(terrain, art.env_obs_groups()))
    return art, env, art.build(env.get_observations(), str(artifact_dir), getattr(env, "actuation", None))


def record(artifact_dir: str | Path, terrain: str, difficulty: float, *, name: str = "",
           env_overrides: dict[str, Any] | None = None,
           env_index: int = 0, num_envs: int = 4, tiles: int = 4, seed: int = 0, every: int = 2,
           max_seconds: float = 30.0, size: tuple[int, int] = (480, 360), view=None, depth_every: float = 1.0,
           say=None) -> Recording:
    """Frames of env `env_index` (its robot, every `every`-th policy step) until its first episode ends; `name`
    labels the frames (default: the policy's own name, else its directory's). `say(text)` hears how far it is."""
    import torch

    from sim.math import mat_yaw, wrap_angle
    from sim.render import Recorder, View, caption

    if not 0 <= env_index < num_envs:
        raise ValueError(f"env index {env_index} is outside the {num_envs} envs")
    say = say or (lambda text: None)
    say(f"building the evaluation env ({terrain} @ {difficulty:g}, {num_envs} envs)")
    art, env, policy = single_policy_env(artifact_dir, terrain, difficulty, num_envs, name=name, tiles=tiles,
                                         seed=seed, overrides=env_overrides)
    say(f"rendering env {env_index}'s first episode (at most {max_seconds:g} s)")
    recorder = Recorder(env.backend.model, *size, view=view or View())
    rec = Recording(fps=1.0 / (env.dt * every))
    obs = env.reset()
    i = env_index
    try:
        with torch.inference_mode():
            for step in range(int(max_seconds / env.dt)):
                t = step * env.dt
                if "depth" in obs.keys() and step % max(1, round(depth_every / env.dt)) == 0:
                    rec.depth.append((t, obs["depth"][i].numpy().copy()))
                if step and step % round(5.0 / env.dt) == 0:
                    say(f"{t:.0f} s of the episode rendered")
                if step % every == 0:
                    img = recorder.frame(env.backend.qpos(i))
                    rec.frames.append(caption(img, f"{art.name}  {terrain} @ {difficulty:g}  t {t:4.1f} s"))
                prev, target, psi = env._state, env.target_pos[i].cpu().numpy(), float(env.target_heading[i])
                obs, _, dones, extras = env.step(policy(obs))
                if hasattr(policy, "reset"):
                    policy.reset(dones)
                ended = list(extras["episode_end"]["ids"])
                if i in ended:
                    won = bool(np.asarray(extras["episode_end"]["success"])[ended.index(i)])
                    rec.outcome = "success" if won else ("timeout" if bool(extras["time_outs"][i]) else "fell")
                    rec.seconds = (step + 1) * env.dt
                    prev = prev.numpy()
                    rec.distance = float(np.linalg.norm(prev.base_pos[i, :2] - target[:2]))
                    heading_error = abs(float(wrap_angle(mat_yaw(prev.rot[i:i + 1])[0] - psi)))
                    rec.frames.append(caption(rec.frames[-1], f"{rec.outcome}: {rec.distance:.2f} m, "
                                                              f"{heading_error:.2f} rad from the target", 1))
                    break
            else:
                rec.outcome, rec.seconds = "cut", max_seconds
                rec.distance = float(np.linalg.norm(env._state.numpy().base_pos[i, :2] - target[:2]))
    finally:
        recorder.close()
    return rec
