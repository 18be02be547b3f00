"""Slow learning check: PPO on `walk` through the real expert stage raises the mean reward in 30 iterations.

Early on the reward is dominated by the termination penalty (the untrained robot flips over); PPO first learns to stop
flailing, which is what this measures. Calibrated on 2 busy cores (64 envs, 30 iterations, 25-40 s per run): the
mean step reward of the last 5 iterations exceeds the first 5's by +5.5 / +5.8 / +7.0 (seeds 0 / 1 / 2); with the
learning rate ~0 (1e-12, fixed schedule) it moves by +0.09 / -0.20 / +0.42 (iteration-to-iteration noise ~0.7).
Under half-mirrored mini-batches (`symmetry_fraction: 0.5`) with the mirrored rows in the schedule's KL the rate sat
at its floor and the gain was -0.04; with the originals' KL alone it is +6.1, and +6.4 under today's defaults (fp32,
full mirroring; seed 0, AMD EPYC, 2026-12-21).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import torch

from orchestrator.context import WorkerContext

ITERATIONS, WINDOW, MIN_GAIN = 30, 5, 2.5
# smaller nets than the paper-scale default learn visibly within 30 iterations (the default's gain is ~2.5-4)
NETS = {"actor_hidden_dims": [128, 64], "critic_hidden_dims": [128, 64]}


def walk_reward_curve(root: Path, seed: int = 0, **ppo) -> list[float]:
    """Mean reward per step of every iteration of a small walk expert trained by the real expert stage."""
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage

    # one difficulty row: the curriculum cannot move robots to other terrain and change the reward by itself
    cfg = ExpertConfig(terrains={"walk": 1.0}, num_envs=64, iterations=ITERATIONS, eval_episodes=0, seed=seed,
                       env={"num_rows": 1, "nthread": 1}, ppo={**NETS, **ppo})
    out = ExpertStage(cfg).run(WorkerContext(root, {}, 1))
    with open(Path(out.path) / "curves.csv") as f:
        return [float(row["mean_step_reward"]) for row in csv.DictReader(f)]


def reward_gain(curve: list[float]) -> float:
    return float(np.mean(curve[-WINDOW:]) - np.mean(curve[:WINDOW]))


@pytest.mark.slow
def test_ppo_on_walk_raises_mean_reward(tmp_path):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        curve = walk_reward_curve(tmp_path)
    finally:
        torch.set_num_threads(threads)
    assert len(curve) == ITERATIONS
    gain = reward_gain(curve)
    assert gain > MIN_GAIN, f"mean step reward rose by only {gain:.2f} (need > {MIN_GAIN}): {np.round(curve, 2)}"
