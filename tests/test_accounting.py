"""Simulations reset after diverging are counted per iteration in the curves (and so in MLflow)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_nan_resets_reach_the_curves(tmp_path):
    import torch

    from orchestrator.context import WorkerContext
    from sim.env import ParkourEnv
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage
    from stages.models_io import load_checkpoint

    cfg = ExpertConfig(terrains={"walk": 1.0}, num_envs=4, iterations=2, eval_episodes=0, env={"num_rows": 1},
                       ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16],
                            "num_mini_batches": 1, "num_learning_epochs": 1})
    # the env counts a simulation whose state went non-finite, and resets it
    env = ParkourEnv(cfg.env_config(num_envs=4))
    env.backend._qpos[1, 0] = np.nan
    _, reward, done, extras = env.step(torch.zeros(4, 12))
    assert extras["log"]["/sim/nan_resets"] == 1.0 and bool(done[1]) and torch.isfinite(reward).all()

    out = ExpertStage(cfg).run(WorkerContext(tmp_path, {}, 1))
    rows = load_checkpoint(out.path / "policy.pt")["infos"]["curves"]
    assert [r["sim_nan_resets"] for r in rows] == [0.0, 0.0]  # per iteration, not the env's running total
    logged = [json.loads(line)["metrics"] for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert all("sim_nan_resets" in m for m in logged)  # what the driver mirrors into MLflow


class DivergingStage:
    """Logs three iterations, then samples actions from a std that went negative: torch's own check fails."""

    kind = "t_diverge"

    def __init__(self, config):
        self.config = config

    def run(self, ctx):
        import torch

        for step in range(1, 4):
            ctx.log_metrics({"loss": 1.0 / step}, step=step)
        torch.distributions.Normal(torch.zeros(12), torch.full((12,), -0.1)).sample()


def test_a_diverged_training_names_stage_iteration_and_quantity(tmp_path, store_home, monkeypatch):
    from orchestrator.engine import Engine
    from orchestrator.loader import load_pipeline
    from registry import Registry
    from stages.base import StageConfig, register_stage_kind

    monkeypatch.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")
    register_stage_kind("t_diverge", f"{__name__}:DivergingStage", StageConfig)
    path = tmp_path / "p.yaml"
    path.write_text("stages:\n  expert_jump: {kind: t_diverge}\n")
    report = Engine(load_pipeline(path), Registry()).run()
    [outcome] = report.stages
    assert (outcome.id, outcome.status) == ("expert_jump", "failed")
    assert outcome.error == "training diverged at iteration 4: the action std is NaN or out of range (ValueError)"
