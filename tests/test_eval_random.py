"""Randomised evaluation: every roll-out on a fresh course, rates with intervals that seeds agree within."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from stages.evaluate.table import wilson_interval

WALK_EXPERT = Path(__file__).resolve().parents[1] / "checkpoints" / "lt_expert_walk_tuned"


def test_wilson_interval():
    lo, hi = wilson_interval(5, 10)
    assert abs(lo - 0.2366) < 1e-3 and abs(hi - 0.7634) < 1e-3  # the textbook value for 5 of 10
    assert wilson_interval(0, 20)[0] == 0.0 and 0.15 < wilson_interval(0, 20)[1] < 0.17  # 0 % is not "surely 0"
    assert wilson_interval(20, 20)[1] == 1.0 and wilson_interval(0, 0) == (0.0, 1.0)
    narrow, wide = wilson_interval(500, 1000), wilson_interval(5, 10)
    assert narrow[1] - narrow[0] < 0.07 < wide[1] - wide[0]


def _evaluate(seed: int, episodes: int) -> dict:
    from orchestrator.cli import app

    res = CliRunner().invoke(app, ["evaluate", str(WALK_EXPERT), "--terrain", "walk", "--difficulty", "0.3",
                                   "--episodes", str(episodes), "--num-envs", str(episodes // 2), "--seed", str(seed),
                                   "--json"])
    assert res.exit_code == 0, res.output
    (row,) = json.loads(res.stdout)
    return row


def test_two_seeds_agree_within_their_intervals_on_distinct_courses():
    """A committed walk expert on walk: other seeds draw other courses (other tiles, spawns, goals), yet the rates
    agree within their 95 % intervals, and every roll-out ran on a course of its own."""
    episodes = 32
    a, b = _evaluate(0, episodes), _evaluate(1, episodes)
    for row in (a, b):
        assert row["episodes"] == episodes and row["distinct_courses"] >= min(episodes, 100)
        assert row["ci_low"] <= row["success_rate"] <= row["ci_high"]
        assert 0.05 < row["success_rate"] < 0.95  # a cell that can move, so the comparison can fail
    assert a["ci_low"] <= b["ci_high"] and b["ci_low"] <= a["ci_high"]


def test_seeds_build_other_courses_and_one_seed_the_same():
    import numpy as np

    from sim.env import ParkourEnv
    from stages.evaluate.config import EvaluateConfig

    def world(seed: int):
        cfg = EvaluateConfig(terrains=["walk"], difficulty=0.3, episodes=4, num_envs=1, seed=seed)
        return ParkourEnv(cfg.env_config("walk", ("proprio", "command"), 1, 1)).world

    w0, w0b, w1 = world(0), world(0), world(1)
    assert np.array_equal(w0.hfield, w0b.hfield) and not np.array_equal(w0.hfield, w1.hfield)
    assert w0.num_rows * w0.num_cols == 4
