"""Seeds and sweeps as part of a pipeline (orchestrator/expand.py): groups in the registry, one-to-one fan-out and
whole-group inputs, a fourth seed that trains one stage, sweep names and keys, and the bad input rejected at load."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
import seed_kinds  # noqa: F401 — registers t_seeded, t_rollouts
import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds

from orchestrator.engine import Engine
from orchestrator.errors import PipelineError
from orchestrator.keys import content_key
from orchestrator.loader import load_pipeline, parse_pipeline
from orchestrator.plan import plan
from registry import Registry

GROUPED = """\
name_prefix: g_
stages:
  expert: {kind: t_seeded, replicates: 3, config: {rate: 0.6, spread: 0.1}}
  tune: {kind: t_seeded, config: {rate: 0.7}, inputs: {init_from: "${expert}"}}
  evaluate: {kind: t_rollouts, inputs: {policies: ["${tune[*]}"]}}
"""


@pytest.fixture(autouse=True)
def pinned_code_version(monkeypatch):
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "seed-tests")


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "p.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def statuses(report) -> dict[str, str]:
    return {o.id: o.status for o in report.stages}


def test_three_seeds_are_three_versions_in_one_group_and_a_fourth_trains_one_stage(tmp_path, store_home):
    path = write(tmp_path, GROUPED)
    p = load_pipeline(path)
    assert p.order == ["expert-s0", "expert-s1", "expert-s2", "tune-s0", "tune-s1", "tune-s2", "evaluate"]
    assert [str(p.stages[f"tune-s{k}"].inputs["init_from"]) for k in range(3)] == \
        ["${expert-s0}", "${expert-s1}", "${expert-s2}"]  # one-to-one, the seeds carried down
    assert [str(r) for r in p.stages["evaluate"].inputs["policies"]] == ["${tune-s0}", "${tune-s1}", "${tune-s2}"]
    first = Engine(p, Registry()).run()
    assert first.ok and set(statuses(first).values()) == {"done"}
    reg = Registry()
    group = [r for r in reg.list() if r.metadata.get("group") == "g_expert"]
    assert [(r.name, r.version, r.metadata["seed"], r.config.get("seed")) for r in group] == \
        [(f"g_expert-s{k}", 1, k, k) for k in range(3)]
    assert len({r.content_key for r in group}) == 3
    assert group[0].metadata["group_seeds"] == [0, 1, 2]
    runs = reg.mirror.client.search_runs([reg.mirror.experiment_id("p")], "tags.`parkour.group` = 'g_expert'")
    assert sorted(r.data.tags["parkour.seed"] for r in runs) == ["0", "1", "2"]  # the MLflow UI's group-by
    from typer.testing import CliRunner

    from orchestrator.cli import app

    env = {"PARKOUR_HOME": str(store_home), "COLUMNS": "120"}
    listed = CliRunner().invoke(app, ["registry", "list"], env=env).stdout
    row = ["g_expert-s2@v1", "expert", "g_expert", "seed", "2"]
    assert any(line.split()[:5] == row for line in listed.splitlines()), listed
    shown = CliRunner().invoke(app, ["registry", "show", "g_tune-s1"], env=env).stdout
    assert "group: g_tune: seed 1 of 0, 1, 2" in shown

    path.write_text(path.read_text().replace("replicates: 3", "replicates: 4"))
    rows = {r.id: r.status for r in plan(load_pipeline(path), Registry())}
    assert rows == {"expert-s0": "cached", "expert-s1": "cached", "expert-s2": "cached", "expert-s3": "run",
                    "tune-s0": "cached", "tune-s1": "cached", "tune-s2": "cached", "tune-s3": "run",
                    "evaluate": "run"}
    second = Engine(load_pipeline(path), Registry()).run()
    assert [o.id for o in second.stages if o.status == "done"] == ["expert-s3", "tune-s3", "evaluate"]
    assert len([r for r in Registry().list() if r.metadata.get("group") == "g_expert"]) == 4


def test_seed_zero_keeps_the_key_of_the_stage_without_seeds(tmp_path, store_home):
    path = write(tmp_path, "stages:\n  a: {kind: t_seeded, config: {rate: 0.5}}\n")
    Engine(load_pipeline(path), Registry()).run()
    path.write_text("stages:\n  a: {kind: t_seeded, replicates: 2, config: {rate: 0.5}}\n")
    report = Engine(load_pipeline(path), Registry()).run()
    assert statuses(report) == {"a-s0": "cached", "a-s1": "done"}
    rec = Registry().resolve("a-s0")
    assert rec.metadata["same_as"] == "a@v1" and rec.metadata["group"] == "a"


def test_sweep_expands_to_readable_names_and_keys_and_composes_with_replicates():
    p = parse_pipeline(textwrap.dedent("""\
        stages:
          base: {kind: t_seeded}
          tune:
            kind: t_seeded
            seeds: [3, 7]
            sweep: {learning_rate: [1.0e-4, 3.0e-5], rate: [0.5]}
            inputs: {init_from: "${base}"}
          follow: {kind: t_seeded, inputs: {init_from: "${tune}"}}
          all: {kind: t_rollouts, inputs: {policies: ["${follow[*]}"]}}
        """))
    names = [f"tune-learning_rate_{lr}-rate_0p5-s{s}" for lr in ("1e-4", "3e-5") for s in (3, 7)]
    assert p.groups["tune"] == names
    assert p.groups["tune-learning_rate_3e-5-rate_0p5"] == names[2:]
    st = p.stages[names[3]]
    assert (st.config.learning_rate, st.config.rate, st.config.seed, st.group, st.point) == \
        (3e-5, 0.5, 7, "tune-learning_rate_3e-5-rate_0p5", {"learning_rate": 3e-5, "rate": 0.5})
    assert str(st.inputs["init_from"]) == "${base}"  # one stage feeds every seed and point
    # downstream follows the sweep point and the seed
    assert str(p.stages["follow-learning_rate_3e-5-rate_0p5-s7"].inputs["init_from"]) == "${" + names[3] + "}"
    assert len(p.stages["all"].inputs["policies"]) == 4
    keys = {content_key(s.kind, s.config, {}) for s in (p.stages[n] for n in names)}
    assert len(keys) == 4
    same = p.stages[names[0]].config.model_copy(update={"learning_rate": 1e-4, "rate": 0.5, "seed": 3})
    assert content_key("t_seeded", same, {}) == content_key("t_seeded", p.stages[names[0]].config, {})


def test_pipeline_default_replicates_every_stage_but_gathers_and_light_ones():
    p = parse_pipeline(textwrap.dedent("""\
        replicates: 2
        stages:
          copy: {kind: t_copy}
          a: {kind: t_seeded}
          one: {kind: t_seeded, replicates: 1}
          ev: {kind: t_rollouts, inputs: {policies: ["${a[*]}"]}}
        """))
    assert p.order == ["copy", "a-s0", "a-s1", "one", "ev"]


def test_plan_shows_the_fan_out(tmp_path, store_home):
    from typer.testing import CliRunner

    from orchestrator.cli import app

    path = write(tmp_path, GROUPED)
    out = CliRunner().invoke(app, ["pipeline", "plan", str(path), "--json"], env={"PARKOUR_HOME": str(store_home)})
    rows = {r["id"]: r for r in __import__("json").loads(out.stdout)}
    assert rows["tune-s1"]["from"] == "expert-s1" and rows["evaluate"]["from"] == "tune[*] (3)"
    forced = CliRunner().invoke(app, ["pipeline", "plan", str(path), "--force", "expert"],
                                env={"PARKOUR_HOME": str(store_home)})
    assert forced.exit_code == 0, forced.output


@pytest.mark.parametrize("text, line, message", [
    ("stages:\n  a: {kind: t_seeded, replicates: 0}\n", 2, "greater than or equal to 1"),
    ("stages:\n  a:\n    kind: t_seeded\n    sweep: {learning_rat: [1, 2]}\n", 4, "config lacks"),
    ("stages:\n  a: {kind: t_seeded, replicates: 3}\n  b:\n    kind: t_seeded\n    replicates: 2\n"
     "    inputs: {init_from: \"${a}\"}\n", 6, "fan-out between groups of different sizes"),
    ("stages:\n  a: {kind: t_seeded, replicates: 2}\n  ev: {kind: t_rollouts, inputs: {policies: [\"${a[*]}\"]}}\n"
     "comparisons:\n  x:\n    a: a\n    b: nope\n    evaluation: ev\n", 7, "no stage 'nope'"),
    ("stages:\n  a: {kind: t_seeded, replicates: 2, config: {seed: 4}}\n", 2, "seed is set by"),
    ("stages:\n  a:\n    kind: t_seeded\n    sweep: {rate: [0.5, 2.0]}\n", 4, "rate_2"),
])
def test_bad_seeds_and_sweeps_are_rejected_at_load_time_with_file_and_line(text, line, message):
    with pytest.raises(PipelineError) as e:
        parse_pipeline(text, file="bad.yaml")
    assert str(e.value).startswith(f"bad.yaml:{line}:") and message in str(e.value), str(e.value)


def test_a_failed_seed_leaves_its_group_incomplete(tmp_path, store_home):
    import numpy as np

    from orchestrator.comparisons import pipeline_groups
    from stages.evaluate.stats import compare, summarize

    path = write(tmp_path, """\
        stages:
          a: {kind: t_seeded, replicates: 3, config: {rate: 0.8, fail_seeds: [1]}}
          b: {kind: t_seeded, replicates: 3, config: {rate: 0.2}}
          ev: {kind: t_rollouts, inputs: {policies: ["${a[*]}", "${b[*]}"]}}
        comparisons:
          ab: {a: a, b: b, evaluation: ev}
        """)
    p = load_pipeline(path)
    report = Engine(p, Registry()).run()
    # the evaluation of the whole groups runs on the seeds that finished
    assert statuses(report)["a-s1"] == "failed" and statuses(report)["ev"] == "done" and not report.ok
    assert len(Registry().resolve("ev").parents) == 5
    a, b, terrains = pipeline_groups(p, Registry(), "ab")
    assert a.expected == (0, 1, 2) and a.failed == (1,) and terrains == ["walk"]
    s = summarize(a, ["walk"], np.random.default_rng(0))
    assert s.incomplete == "incomplete: seed 1 (no artifact)" and sorted(s.per_seed) == [0, 2]
    assert not s.mean and s.iqm is None  # not averaged over the seeds that finished
    result = compare(a, b, ["walk"], np.random.default_rng(0))
    assert not result.settled and "incomplete" in result.verdict and result.difference is None


def test_a_grid_too_large_fails_at_load_time():
    with pytest.raises(PipelineError, match=r"bad.yaml:4: .*would become 1331 stages"):
        parse_pipeline("stages:\n  a:\n    kind: t_seeded\n    sweep: {rate: [%s], learning_rate: [%s], sleep: [%s]}\n"
                       % ((", ".join(str(i / 10) for i in range(11)),) * 3), file="bad.yaml")
    with pytest.raises(PipelineError, match=r"bad.yaml:2: .*replicates: 100000: at most 1000"):
        parse_pipeline("stages:\n  a: {kind: t_seeded, replicates: 100000}\n", file="bad.yaml")


def test_add_terrain_extends_a_replicated_sweep_seed_by_seed():
    import yaml

    from orchestrator.extend import new_entries

    smoke = Path(__file__).parent / "fixtures" / "smoke.yaml"
    entries = new_entries(load_pipeline(smoke), "stepping_stones", 0.1)
    assert entries["finetune_stepping_stones"]["inputs"] == {"start": "${finetune}"}
    assert "learning_rate" not in entries["finetune_stepping_stones"]["config"]  # the member's sweep value is not copied
    data = yaml.safe_load(smoke.read_text())
    data["stages"].update(entries)
    p = parse_pipeline(yaml.safe_dump(data), file="extended.yaml")
    assert str(p.stages["finetune_stepping_stones-learning_rate_3e-5-s1"].inputs["start"]) == \
        "${finetune-learning_rate_3e-5-s1}"
    assert len(p.stages["evaluate_stepping_stones"].inputs["policies"]) == 8
