"""The benchmarks print one JSON line (rsl_rl's model printout kept off stdout) and name a bad --stage in one line."""

import json

import pytest

from typer.testing import CliRunner

from orchestrator.cli import app


def test_bench_train_prints_collection_and_iteration_rates():
    result = CliRunner().invoke(app, ["bench", "train", "--num-envs", "8", "--iterations", "1", "--threads", "1",
                                      "--epochs", "2", "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.stdout.strip().splitlines()[-1])
    assert len(result.stdout.strip().splitlines()) == 1
    assert row["num_envs"] == 8 and row["steps_per_iteration"] == 8 * 24 and row["num_learning_epochs"] == 2
    assert 0 < row["ratio"] <= 1.0 and row["iteration_steps_per_s"] <= row["collect_steps_per_s"]
    # bare physics of the same world, in the same run; one round: its range is the median
    assert row["physics_steps_per_s"] > 0 and row["physics_threads"] == 1
    expected = row["iteration_steps_per_s"] / row["physics_steps_per_s"]
    assert row["iteration_to_physics"]["median"] == pytest.approx(expected, abs=2e-3)
    assert row["iteration_to_physics"]["range"] == [row["iteration_to_physics"]["median"]] * 2
    assert 0 < row["iteration_to_physics_cpu"]["median"] and row["cpu_model"] and row["load_1m"] >= 0


def test_bench_train_names_a_bad_ppo_override():
    bad = CliRunner().invoke(app, ["bench", "train", "--symmetry-fraction", "0.7"])
    assert bad.exit_code == 2 and "symmetry_fraction must be 1 or at most 0.5" in bad.output
    bad = CliRunner().invoke(app, ["bench", "train", "--epochs", "0"])
    assert bad.exit_code == 2 and "greater than or equal to 1" in bad.output


def test_bench_train_names_a_stage_that_is_not_an_expert():
    result = CliRunner().invoke(app, ["bench", "train", "--config", "tests/fixtures/smoke.yaml", "--stage", "nope"])
    assert result.exit_code == 2
    assert "tests/fixtures/smoke.yaml" in result.stderr and "'nope' is not an expert stage" in result.stderr


def test_bench_student_times_the_forward_pass():
    result = CliRunner().invoke(app, ["bench", "student", "--num-envs", "8", "--steps", "2", "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.stdout)
    assert row["num_envs"] == 8 and row["steps"] == 2 and row["target_ms"] == 10.0
    assert 0 < row["forward_ms_best"] <= row["forward_ms_median"]
    bad = CliRunner().invoke(app, ["bench", "student", "--new-fraction", "1.5"])
    assert bad.exit_code == 2 and "--new-fraction" in bad.output


def test_bench_env_both_reports_the_student_to_expert_ratio():
    result = CliRunner().invoke(app, ["bench", "env", "--obs", "both", "--num-envs", "4", "--steps", "2",
                                      "--num-rows", "1", "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.output.strip().splitlines()[-1])
    lo, hi = out["student_to_expert_range"]
    assert 0 < lo <= out["student_to_expert"] <= hi and out["rounds"] == 6
    assert out["student_steps_per_s"] > 0 and isinstance(out["ray_packets"], bool)
    bad = CliRunner().invoke(app, ["bench", "env", "--obs", "depth"])
    assert bad.exit_code != 0 and "--obs must be one of" in bad.output


def test_depth_bench_prints_a_line_per_env_count_and_names_a_bad_terrain():
    result = CliRunner().invoke(app, ["sim", "depth-bench", "--num-envs", "2", "--num-envs", "3", "--repeats", "1",
                                      "--threads", "1"])
    assert result.exit_code == 0, result.output
    rows = [json.loads(line) for line in result.stdout.strip().splitlines()]
    assert [r["num_envs"] for r in rows] == [2, 3] and all(r["cams"] == 4 and r["render_ms"] > 0 for r in rows)
    bad = CliRunner().invoke(app, ["sim", "depth-bench", "--terrain", "nope"])
    assert bad.exit_code == 1 and bad.stderr.count("\n") == 1 and "unknown terrain 'nope'" in bad.stderr


def test_bench_pipeline_refuses_a_pipeline_that_is_not_cached(parkour_home):
    result = CliRunner().invoke(app, ["bench", "pipeline", "tests/fixtures/smoke.yaml", "--repeat", "1"],
                                env={"PARKOUR_HOME": str(parkour_home)})
    assert result.exit_code == 1 and "stages are not cached" in result.stderr and "Traceback" not in result.output
