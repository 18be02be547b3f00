"""`parkour pipeline run --until-settled` and `parkour compare` on tiny seeded stages (tests/seed_kinds.py): the loop
adds one seed an arm per round and stops at the first seed count whose interval excludes zero, or at --max-seeds."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest
import seed_kinds  # noqa: F401 — registers t_seeded, t_rollouts
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.comparisons import pipeline_groups
from orchestrator.loader import load_pipeline
from registry import Registry
from stages.evaluate.stats import Group, compare

# seeded so that 2 and 3 seeds an arm leave the interval across 0 and 4 seeds settle it (checked below, not assumed)
PIPELINE = """\
name_prefix: st_
stages:
  a: {kind: t_seeded, replicates: 2, config: {rate: RATE_A, spread: 0.08}}
  b: {kind: t_seeded, replicates: 2, config: {rate: 0.45, spread: 0.08}}
  ev: {kind: t_rollouts, config: {episodes: 40}, inputs: {policies: ["${a[*]}", "${b[*]}"]}}
comparisons:
  ab: {a: a, b: b, evaluation: ev, terrain: walk}
"""


@pytest.fixture(autouse=True)
def pinned_code_version(monkeypatch):
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "seed-tests")


def cli(home, *args):
    result = CliRunner().invoke(app, list(args), env={"PARKOUR_HOME": str(home), "PARKOUR_CODE_VERSION": "seed-tests"})
    return result


def first(group: Group, n: int) -> Group:
    return Group(group.name, {s: c for s, c in group.cells.items() if s < n}, tuple(range(n)))


def test_until_settled_stops_at_the_first_seed_count_that_settles_it(tmp_path, store_home):
    path = tmp_path / "p.yaml"
    path.write_text(PIPELINE.replace("RATE_A", "0.6"))
    out = cli(store_home, "pipeline", "run", str(path), "--until-settled", "ab", "--max-seeds", "6", "--json")
    assert out.exit_code == 0, out.output
    rounds = json.loads(out.stdout)["rounds"]
    assert [(r["seeds"], r["settled"]) for r in rounds] == [([2, 2], False), ([3, 3], False), ([4, 4], True)]
    # the stop is the first settled count: the same verdicts from the seeds' data cut to 2, 3 and 4 seeds
    p = load_pipeline(path, {"a": [0, 1, 2, 3], "b": [0, 1, 2, 3]})
    a, b, terrains = pipeline_groups(p, Registry(), "ab")
    assert sorted(a.cells) == [0, 1, 2, 3] and terrains == ["walk"]
    verdicts = [compare(first(a, n), first(b, n), terrains, np.random.default_rng(0)).settled for n in (2, 3, 4)]
    assert verdicts == [False, False, True]
    # each round trained only its new seeds: every seed registered once
    names = sorted(r.name for r in Registry().list() if r.metadata.get("group") in ("st_a", "st_b"))
    assert names == [f"st_{arm}-s{k}" for arm in "ab" for k in range(4)]

    shown = cli(store_home, "compare", "st_a", "st_b", "--terrain", "walk")
    assert shown.exit_code == 0, shown.output
    assert shown.stdout.strip().splitlines()[-1].startswith("settled: st_a is better")
    assert "4×40 seeds × roll-outs" in shown.stdout
    evaluation = cli(store_home, "registry", "show", "st_ev")
    assert "over seeds (success in %, 95 % intervals):" in evaluation.stdout
    assert "st_b on walk:" in evaluation.stdout and "4×40 seeds × roll-outs" in evaluation.stdout


def test_until_settled_gives_up_at_max_seeds_on_noise_and_compare_says_not_settled(tmp_path, store_home):
    path = tmp_path / "p.yaml"
    path.write_text(PIPELINE.replace("RATE_A", "0.45"))
    out = cli(store_home, "pipeline", "run", str(path), "--until-settled", "ab", "--max-seeds", "3")
    assert out.exit_code == 0, out.output
    assert "ab: stopped at 3 seed(s) an arm, not settled (--max-seeds 3 spent)" in out.stdout
    shown = cli(store_home, "compare", "st_a", "st_b", "--json")
    result = json.loads(shown.stdout)
    assert result["settled"] is False and result["verdict"].startswith("not settled")
    assert result["seeds"] == [3, 3] and result["difference"]["low"] < 0 < result["difference"]["high"]


def test_bad_comparison_names_are_one_line_errors(tmp_path, store_home):
    path = tmp_path / "p.yaml"
    path.write_text(PIPELINE.replace("RATE_A", "0.6"))
    out = cli(store_home, "pipeline", "run", str(path), "--until-settled", "nope")
    assert out.exit_code == 2 and "no comparison 'nope' (comparisons: ab)" in out.output
    missing = cli(store_home, "compare", "st_a", "nothing")
    assert missing.exit_code == 2 and missing.output.startswith("error: no artifact st_a@latest")
