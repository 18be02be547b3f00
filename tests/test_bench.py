"""The benchmarks print one JSON line (rsl_rl's model printout kept off stdout) and name a bad --stage in one line."""

import json

from typer.testing import CliRunner

from orchestrator.cli import app


def test_bench_train_prints_collection_and_iteration_rates():
    result = CliRunner().invoke(app, ["bench", "train", "--num-envs", "8", "--iterations", "1", "--threads", "1",
                                      "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.stdout.strip().splitlines()[-1])
    assert len(result.stdout.strip().splitlines()) == 1
    assert row["num_envs"] == 8 and row["steps_per_iteration"] == 8 * 24
    assert 0 < row["ratio"] <= 1.0 and row["iteration_steps_per_s"] <= row["collect_steps_per_s"]


def test_bench_train_names_a_stage_that_is_not_an_expert():
    result = CliRunner().invoke(app, ["bench", "train", "--config", "pipelines/smoke.yaml", "--stage", "nope"])
    assert result.exit_code == 2
    assert "pipelines/smoke.yaml" in result.stderr and "'nope' is not an expert stage" in result.stderr
