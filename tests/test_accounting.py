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


def test_a_nan_action_is_counted_and_reset_not_fed_to_the_physics():
    import torch

    from sim.config import EnvConfig
    from sim.env import ParkourEnv

    env = ParkourEnv(EnvConfig(terrains={"walk": 1.0}, num_envs=3, num_rows=1))
    actions = torch.zeros(3, 12)
    actions[2, 5] = float("nan")
    obs, reward, done, extras = env.step(actions)
    assert extras["log"]["/sim/nan_actions"] == 1.0 and extras["log"]["/sim/nan_resets"] == 1.0
    assert done.tolist() == [False, False, True] and torch.isfinite(reward).all()
    assert all(torch.isfinite(v).all() for v in obs.values())
    assert env.backend.state().joint_pos.isfinite().all()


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


def test_a_resumed_artifact_says_where_it_resumed(tmp_path, store_home, monkeypatch):
    import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds

    from orchestrator.engine import Engine
    from orchestrator.loader import load_pipeline
    from orchestrator.plan import plan, workdir
    from registry import Registry

    monkeypatch.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")
    path = tmp_path / "p.yaml"
    path.write_text("stages:\n  a: {kind: t_expert, config: {steps: 4}}\n  b: {kind: t_expert, config: {steps: 4, "
                    "value: 2}}\n")
    reg = Registry()
    wd = workdir(reg, plan(load_pipeline(path), reg)[0].key)  # a's: an attempt killed after two iterations
    wd.mkdir(parents=True)
    (wd / "checkpoint.pt").write_text('{"step": 2}')
    (wd / "metrics.jsonl").write_text("".join(json.dumps({"step": s, "metrics": {"reward": s}}) + "\n"
                                              for s in (1, 2)))
    assert Engine(load_pipeline(path), reg).run().ok
    a, b = reg.resolve("a@v1"), reg.resolve("b@v1")
    assert a.metadata["resumed_from"] == 2 and a.metadata["resumed_at_iteration"] == 2
    assert "resumed_at_iteration" not in b.metadata
