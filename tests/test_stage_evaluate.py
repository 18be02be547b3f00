"""Evaluate stage, Table-3 matrix, `parkour evaluate --json` and `parkour report` on an untrained tiny expert."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from orchestrator.context import WorkerContext
from stages.base import InputArtifact
from stages.evaluate.config import EvaluateConfig
from stages.evaluate.table import Cell, SuccessMatrix


def tiny_expert(root: Path) -> Path:
    """One-iteration walk expert with tiny nets (~5 s): a real artifact directory to evaluate and export."""
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage

    cfg = ExpertConfig(terrains={"walk": 1.0}, num_envs=4, iterations=1, eval_episodes=0, env={"num_rows": 1},
                       ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16],
                            "num_mini_batches": 1, "num_learning_epochs": 1})
    out = ExpertStage(cfg).run(WorkerContext(root / "expert_walk", {}, 1))
    return Path(out.path)


@pytest.fixture(scope="module")
def expert_dir(tmp_path_factory) -> Path:
    return tiny_expert(tmp_path_factory.mktemp("eval"))


def test_table3_layout_groups_and_bold():
    cells = [Cell(p, t, r, 10) for p, t, r in [
        ("pi_w", "rubble", 0.50), ("pi_f", "rubble", 0.498), ("pi_w", "walk", 0.9), ("pi_f", "walk", 0.2),
        ("pi_w", "gap_climb", 0.1), ("pi_w", "my_terrain", 0.3), ("pi_w", "climb", 0.4), ("pi_f", "climb", 0.3)]]
    m = SuccessMatrix(cells)
    # rows in the paper's groups (experts' terrains, then the combined ones, then the unseen), unknown ones last
    assert m.groups == [["walk", "climb"], ["rubble"], ["gap_climb"], ["my_terrain"]]
    assert m.policies == ["pi_w", "pi_f"]
    assert m.bold("pi_w", "rubble") and m.bold("pi_f", "rubble")  # 49.8 is within 0.5 points of 50.0
    assert m.bold("pi_w", "walk") and not m.bold("pi_f", "walk")
    md = m.to_markdown().splitlines()
    assert md[0] == "| Terrain | pi_w | pi_f |"
    assert md[2] == "| `walk` | **90.0** | 20.0 |"
    assert md[4].replace(" ", "") == "||||"  # group separator before rubble
    assert "| `gap_climb` | **10.0** | – |" in md
    assert m.to_csv().splitlines()[1] == "walk,90.0,20.0"
    assert SuccessMatrix.from_json(m.to_json()).rate("pi_f", "rubble") == pytest.approx(49.8)


def test_config_refuses_bad_input():
    with pytest.raises(ValueError, match="twice"):
        EvaluateConfig(terrains=["walk", "walk"])
    with pytest.raises(ValueError, match="fixed by the evaluate stage"):
        EvaluateConfig(terrains=["walk"], env={"num_rows": 3})
    with pytest.raises(ValueError):
        EvaluateConfig(terrains=["walk"], difficulty=1.5)
    cfg = EvaluateConfig(terrains=["walk"], difficulty=0.7).env_config("walk", ("proprio",))
    assert cfg.num_rows == 1 and cfg.difficulty_range == (0.7, 0.7) and not cfg.curriculum


def test_evaluate_stage_writes_matrix(expert_dir, tmp_path):
    from stages.evaluate.stage import EvaluateStage

    inp = InputArtifact("expert_walk", 3, "expert", expert_dir, ("walk",))
    cfg = EvaluateConfig(terrains=["walk"], episodes=4, num_envs=4)
    out = EvaluateStage(cfg).run(WorkerContext(tmp_path / "wd", {"policies": [inp]}, 1))
    assert out.kind == "evaluation"
    assert sorted(p.name for p in out.path.iterdir()) == ["config.json", "matrix.csv", "matrix.json", "matrix.md"]
    rate = out.metrics["success/expert_walk/walk"]
    assert 0.0 <= rate <= 1.0
    assert out.metadata["parents"] == ["expert_walk@v3"]
    assert out.metadata["per_policy"] == {"expert_walk@v3": {"walk": rate}}
    rows = json.loads((out.path / "matrix.json").read_text())
    assert rows == [{"policy": "expert_walk", "terrain": "walk", "success_rate": rate, "episodes": 4}]
    assert (out.path / "matrix.md").read_text().splitlines()[0] == "| Terrain | expert_walk |"

    # `parkour report` over a directory of artifacts: the matrix and the expert's curves
    from orchestrator.cli import app

    (tmp_path / "arts").mkdir()
    for name, src in (("evaluate", out.path), ("expert_walk", expert_dir)):
        (tmp_path / "arts" / name).symlink_to(src)
    res = CliRunner().invoke(app, ["report", str(tmp_path / "arts"), "--out", str(tmp_path / "report")])
    assert res.exit_code == 0, res.output
    md = (tmp_path / "report" / "report.md").read_text()
    assert "| `walk` |" in md and "curves_expert_walk.png" in md
    assert (tmp_path / "report" / "curves_expert_walk.png").stat().st_size > 1000
    assert "<table" in (tmp_path / "report" / "report.html").read_text()


def test_cli_evaluate_json(expert_dir):
    from orchestrator.cli import app

    res = CliRunner().invoke(app, ["evaluate", str(expert_dir), "--terrain", "walk", "--episodes", "2",
                                   "--num-envs", "2", "--difficulty", "0.5", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)
    assert len(rows) == 1 and set(rows[0]) == {"policy", "terrain", "success_rate", "episodes"}
    assert rows[0]["terrain"] == "walk" and rows[0]["episodes"] == 2


def test_cli_evaluate_bad_ref(tmp_path):
    from orchestrator.cli import app

    res = CliRunner().invoke(app, ["evaluate", str(tmp_path), "--terrain", "walk"])
    assert res.exit_code == 2 and "no policy.pt" in res.output
