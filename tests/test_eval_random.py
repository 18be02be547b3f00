"""Randomised evaluation: every roll-out on a fresh course, rates with intervals that seeds agree within."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from stages.evaluate.config import EvaluateConfig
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


def test_every_roll_out_of_a_cell_runs_on_a_course_of_its_own():
    """Roll-out e = n * m + j (episode n of slice env j) runs on course e: the same for every slice, whatever order
    the episodes end in; the first T roll-outs on T different tiles, T * lanes on different courses."""
    import numpy as np
    import torch

    from stages.evaluate.courses import CoursePlan
    from stages.evaluate.runner import make_env

    cfg = EvaluateConfig(terrains=["walk"], difficulty=0.9, episodes=6, num_envs=3)
    assert cfg.num_tiles == 6
    env = make_env(cfg.env_config("walk", ("proprio", "command"), 6, 1))  # two slices of 3 envs
    assert env.world.num_rows * env.world.num_cols == 6
    heights = [env.world.tile(r, c).heights for r in range(env.world.num_rows) for c in range(env.world.num_cols)]
    assert all(not np.array_equal(heights[0], h) for h in heights[1:])  # every tile is a draw of its own
    env.course_plan = plan = CoursePlan.for_env(env, 3)
    env.reset()
    first = (env.curriculum.rows.copy(), env.curriculum.cols.copy(), env.target_pos.clone())
    for k in range(2):
        assert (first[0][:3] == first[0][3:]).all() and (first[1][:3] == first[1][3:]).all()  # slices alike
        assert torch.allclose(first[2][:3], first[2][3:])
    # slice 2's env 0 ends before slice 1's: both still get course 3 for their second episode
    env._reset_envs(np.array([3]))
    env._reset_envs(np.array([0]))
    assert env.curriculum.cols[0] == env.curriculum.cols[3] and torch.allclose(env.target_pos[0], env.target_pos[3])
    tiles = {(int(r), int(c)) for r, c in zip(env.curriculum.rows[[0, 1, 2]], env.curriculum.cols[[0, 1, 2]])}
    assert len(tiles) == 3 and (int(env.curriculum.rows[0]), int(env.curriculum.cols[0])) not in {
        (int(first[0][0]), int(first[1][0]))}
    assert plan.distinct([2, 2, 2]) == 6 and plan.distinct([1, 1, 1]) == 3
    many = CoursePlan(np.full((2, 3), 4), 10, 10)  # 6 tiles x 4 lanes: 24 courses
    assert many.distinct([3] * 10) == 24 and many.distinct([2] * 10) == 20


def test_alone_makes_a_policys_rates_independent_of_its_neighbours():
    """`--alone`: the walk expert's row is the same whether the climb expert is evaluated beside it or not (without
    the flag the two share a simulation and its slice draws other noise)."""
    from orchestrator.cli import app

    def rows(*refs: Path) -> dict:
        res = CliRunner().invoke(app, ["evaluate", *map(str, refs), "--terrain", "walk", "--difficulty", "0.3",
                                       "--episodes", "6", "--num-envs", "6", "--alone", "--json"])
        assert res.exit_code == 0, res.output
        return {r["policy"]: r for r in json.loads(res.stdout)}

    climb = WALK_EXPERT.parent / "lt_expert_climb"
    alone, beside = rows(WALK_EXPERT), rows(WALK_EXPERT, climb)
    assert set(beside) == {WALK_EXPERT.name, climb.name}
    for key in ("success_rate", "episodes", "distinct_courses"):
        assert alone[WALK_EXPERT.name][key] == beside[WALK_EXPERT.name][key]
