"""`parkour bench train`: PPO iteration throughput of the expert training path against collection alone.

Target (issue 5): a whole iteration (collect + update) >= 0.6 x the collection-only rate, i.e. the update costs at
most ~40 % of the wall time. The runs are the real expert stage's: same env, PPO config and iteration loop.
"""

from __future__ import annotations

import resource
import time

import numpy as np
import torch

from stages.expert.config import ExpertConfig


def bench_train(cfg: ExpertConfig, ctx, iterations: int = 5) -> dict:
    """Time `iterations` PPO iterations after one warm-up; `ctx` is a stage context (its workdir is scratch)."""
    from rsl_rl.runners import OnPolicyRunner

    from sim.env import ParkourEnv
    from stages.rl_config import expert_ppo_cfg
    from stages.training import run_iterations

    torch.manual_seed(cfg.seed)
    t0 = time.perf_counter()
    env = ParkourEnv(cfg.env_config())
    runner = OnPolicyRunner(env, expert_ppo_cfg(cfg.ppo), log_dir=None)
    build_s = time.perf_counter() - t0
    curves = run_iterations(runner, env, 1, ctx, ctx.checkpoint_path(), [], checkpoint_every=10 ** 9)  # warm-up
    curves = run_iterations(runner, env, 1 + iterations, ctx, ctx.checkpoint_path(), curves,
                            checkpoint_every=10 ** 9)[1:]
    collect = float(np.median([r["collect_steps_per_s"] for r in curves]))
    whole = float(np.median([r["steps_per_s"] for r in curves]))
    steps = cfg.ppo.num_steps_per_env * cfg.num_envs
    return {
        "num_envs": cfg.num_envs, "terrains": list(cfg.terrains), "symmetry": cfg.ppo.symmetry,
        "mixed_precision": cfg.ppo.mixed_precision,
        "iterations": iterations, "steps_per_iteration": steps,
        "collect_steps_per_s": round(collect, 1), "iteration_steps_per_s": round(whole, 1),
        "ratio": round(whole / collect, 3), "update_s": round(steps / whole - steps / collect, 3),
        "build_s": round(build_s, 2),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }
