"""`parkour bench env`: env throughput against bare `Batch.step` of the same world, in the same run."""

from __future__ import annotations

import resource
import time

import torch

from sim.config import EnvConfig
from sim.layout import CRITIC_OBS, EXPERT_OBS, STUDENT_OBS

OBS_SETS = {
    "expert": tuple(dict.fromkeys(EXPERT_OBS + CRITIC_OBS + ("terrain_id",))),
    "student": tuple(dict.fromkeys(STUDENT_OBS + CRITIC_OBS + ("terrain_id",))),
}
ALL_TERRAINS = ("walk", "climb", "climb_down", "jump", "tables", "rock_pile", "low_wall", "beams", "stepping_stones")


def _bench_config(obs: str, num_envs: int, num_rows: int, terrains: tuple[str, ...], seed: int,
                  backend: str | None = None, device: str | None = None) -> EnvConfig:
    """The benchmark world: every terrain at equal share, `num_rows` difficulty rows; the physics EnvConfig's
    unless `backend` / `device` name another."""
    sim = {k: v for k, v in (("backend", backend), ("device", device)) if v is not None}
    return EnvConfig(num_envs=num_envs, terrains={t: 1.0 for t in terrains}, num_rows=num_rows,
                     obs_groups=OBS_SETS[obs], seed=seed, **sim)


def bench_env(num_envs: int = 256, obs: str = "expert", steps: int = 100, num_rows: int = 5,
              terrains: tuple[str, ...] = ALL_TERRAINS, seed: int = 0, backend: str | None = None,
              device: str | None = None) -> dict:
    from sim.env import ParkourEnv

    torch.set_num_threads(1)
    cfg = _bench_config(obs, num_envs, num_rows, terrains, seed, backend, device)
    t0 = time.perf_counter()
    env = ParkourEnv(cfg)
    build_s = time.perf_counter() - t0
    rng = torch.Generator().manual_seed(seed)
    actions = 0.3 * torch.randn((steps, num_envs, env.num_actions), generator=rng)
    env.step(actions[0])  # warm-up
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k])
    env_s = time.perf_counter() - t0

    # Bare physics: the same backend stepped with constant targets, no observations, rewards or resets.
    t0 = time.perf_counter()
    for _ in range(steps):
        env.backend.bare_step(cfg.decimation)
    physics_s = time.perf_counter() - t0
    env_rate, physics_rate = steps * num_envs / env_s, steps * num_envs / physics_s
    return {
        "num_envs": num_envs, "obs": obs, "backend": env.backend_name, "device": env.sim_device,
        "env_steps_per_s": round(env_rate, 1),
        "physics_steps_per_s": round(physics_rate, 1), "ratio": round(env_rate / physics_rate, 3),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "build_s": round(build_s, 2), "world_tiles": int(env.world.num_rows * env.world.num_cols),
    }


def bench_pair(num_envs: int = 256, steps: int = 40, rounds: int = 6, num_rows: int = 5,
               terrains: tuple[str, ...] = ALL_TERRAINS, seed: int = 0, backend: str | None = None,
               device: str | None = None) -> dict:
    """Student env (depth) against expert env (elevation maps) on one world, in alternating rounds of `steps` steps
    from a reset: both see the same machine load, so their ratio (target >= 0.5) is steadier than two separate runs."""
    from sim.env import ParkourEnv

    torch.set_num_threads(1)
    envs = {obs: ParkourEnv(_bench_config(obs, num_envs, num_rows, terrains, seed, backend, device))
            for obs in ("expert", "student")}
    rng = torch.Generator().manual_seed(seed)
    actions = 0.3 * torch.randn((steps, num_envs, envs["expert"].num_actions), generator=rng)
    rates: dict[str, list[float]] = {obs: [] for obs in envs}
    for _ in range(rounds):
        for obs, env in envs.items():
            env.reset()
            t0 = time.perf_counter()
            for a in actions:
                env.step(a)
            rates[obs].append(steps * num_envs / (time.perf_counter() - t0))
    ratios = sorted(s / e for s, e in zip(rates["student"], rates["expert"]))
    median = {obs: sorted(r)[len(r) // 2] for obs, r in rates.items()}
    return {"num_envs": num_envs, "backend": envs["expert"].backend_name, "device": envs["expert"].sim_device,
            "rounds": rounds, "steps": steps,
            "expert_steps_per_s": round(median["expert"], 1), "student_steps_per_s": round(median["student"], 1),
            "student_to_expert": round(ratios[len(ratios) // 2], 3),
            "student_to_expert_range": [round(ratios[0], 3), round(ratios[-1], 3)],
            "ray_packets": envs["student"].depth.cameras.caster.uses_packets}
