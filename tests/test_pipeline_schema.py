"""Pipeline files: typed configs per kind, input references, DAG checks, one-line errors naming file:line."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.errors import PipelineError
from orchestrator.loader import load_pipeline
from orchestrator.schema import StageRef
from registry.refs import Ref
from pydantic import ConfigDict

from stages.base import STAGE_KINDS, StageConfig, config_class

ROOT = Path(__file__).resolve().parent.parent
PIPELINES = ROOT / "pipelines"
EXPERIMENTS = ROOT / "experiments"
FIXTURES = ROOT / "tests" / "fixtures"

GOOD = """\
name: demo
defaults:
  t_expert: {steps: 4}
stages:
  expert_a:
    kind: t_expert
    config: {value: 1}
  expert_b:
    kind: t_expert
    config: {value: 2, steps: 2}
    inputs: {init_from: "${expert_a}"}
  distill:
    kind: t_distill
    inputs:
      experts: ["${expert_a}", "${expert_b}", "outside@champion"]
  finetune:
    kind: t_finetune
    inputs: {start: "${distill}"}
"""


def write(tmp_path: Path, text: str, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_good_pipeline_is_typed_and_ordered(tmp_path):
    p = load_pipeline(write(tmp_path, GOOD))
    assert p.name == "demo" and p.order == ["expert_a", "expert_b", "distill", "finetune"]
    a, b = p.stages["expert_a"], p.stages["expert_b"]
    assert type(a.config).__name__ == "CountConfig" and a.config.steps == 4 and a.config.value == 1.0  # defaults
    assert b.config.steps == 2  # the stage's own value beats the kind default
    assert b.inputs == {"init_from": StageRef("expert_a")}
    assert p.stages["distill"].inputs["experts"][2] == Ref("outside", alias="champion")
    assert p.stages["finetune"].inputs["start"] == StageRef("distill")  # "one": a single ref, not a list
    assert p.descendants({"expert_b"}) == {"distill", "finetune"}


BAD = {
    "cycle": ("""\
        stages:
          a: {kind: t_expert, inputs: {init_from: "${c}"}}
          b: {kind: t_expert, inputs: {init_from: "${a}"}}
          c: {kind: t_expert, inputs: {init_from: "${b}"}}
        """, 2, "dependency cycle: a -> b -> c -> a"),
    "unknown_kind": ("""\
        stages:
          a:
            kind: t_expert
          b:
            kind: exprt
        """, 5, "stages.b.kind: unknown stage kind 'exprt'"),
    "wrong_type": ("""\
        stages:
          a:
            kind: t_expert
            config:
              steps: many
        """, 5, "stages.a.config.steps: Input should be a valid integer"),
    "typo_field": ("""\
        stages:
          a:
            kind: t_expert
            config: {stpes: 3}
        """, 4, "stages.a.config.stpes: Extra inputs are not permitted"),
    "missing_reference": ("""\
        stages:
          a: {kind: t_expert}
          b:
            kind: t_distill
            inputs:
              experts:
                - ${a}
                - ${nope}
        """, 8, "stages.b.inputs.experts[1]: unknown stage 'nope'"),
    "yaml_syntax": ("""\
        stages:
          a: {kind: t_expert
          b: [1, 2
        """, 3, "YAML syntax error"),
    "bad_input_name": ("""\
        stages:
          a: {kind: t_expert}
          b:
            kind: t_finetune
            inputs: {begin: "${a}"}
        """, 5, "stages.b.inputs.begin: stage kind 't_finetune' takes no input 'begin' (accepts: start)"),
    "missing_required_input": ("""\
        stages:
          b:
            kind: t_finetune
        """, 2, "stages.b.inputs.start: missing input 'start'"),
    "bad_ref": ("""\
        stages:
          b:
            kind: t_finetune
            inputs: {start: distill}
        """, 4, "bad input 'distill': expected ${stage_id}, name@alias or name@v3"),
    "bad_default": ("""\
        defaults:
          t_expert:
            steps: -1
        stages:
          a: {kind: t_expert}
        """, 3, "defaults.t_expert.steps: Input should be greater than or equal to 1"),
    "duplicate_stage": ("""\
        stages:
          a: {kind: t_expert}
          a: {kind: t_expert}
        """, 3, "duplicate key 'a'"),
    "no_stages": ("""\
        name: x
        """, 1, "stages: Field required"),
}


def test_a_merged_mapping_can_be_overridden(tmp_path):
    # YAML's `<<` merge: explicit keys win over merged ones, which is not a duplicate key
    p = load_pipeline(write(tmp_path, """\
        stages:
          a:
            kind: t_expert
            config: &base {value: 1, steps: 3}
          b:
            kind: t_expert
            config:
              <<: *base
              value: 5
        """))
    assert p.stages["b"].config.value == 5.0 and p.stages["b"].config.steps == 3


def test_a_stage_terrain_mix_replaces_the_defaults_mix_while_env_merges(tmp_path):
    p = load_pipeline(write(tmp_path, """\
        defaults:
          finetune:
            terrains: {walk: 0.3, climb: 0.7}
            env: {num_rows: 4, difficulty_ranges: {climb: [0.0, 0.3]}}
        stages:
          alone:
            kind: finetune
            inputs: {start: "student@v1"}
            config: {terrains: {climb_down_stones: 1.0}, env: {difficulty_ranges: {walk: [0.0, 0.5]}}}
          mix:
            kind: finetune
            inputs: {start: "student@v1"}
        """))
    alone, mix = p.stages["alone"].config, p.stages["mix"].config
    assert alone.terrains == {"climb_down_stones": 1.0} and mix.terrains == {"walk": 0.3, "climb": 0.7}
    assert alone.env.given() == {"num_rows": 4, "difficulty_ranges": {"climb": [0.0, 0.3], "walk": [0.0, 0.5]}}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_pipeline_is_one_line_with_file_line_and_field(tmp_path, case):
    text, line, expected = BAD[case]
    path = write(tmp_path, text)
    with pytest.raises(PipelineError) as err:
        load_pipeline(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}:{line}: "), msg
    assert expected in msg, msg


def test_cli_rejects_bad_file_in_one_line_and_writes_nothing(tmp_path, parkour_home):
    path = write(tmp_path, BAD["wrong_type"][0])
    runner = CliRunner()
    for cmd in (["pipeline", "run", str(path)], ["pipeline", "plan", str(path)], ["pipeline", "status", str(path)]):
        result = runner.invoke(app, cmd)
        assert result.exit_code == 2, result.output
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and f"{path}:5: stages.a.config.steps" in lines[0]
    assert not parkour_home.exists()


def test_plugin_kinds_come_from_parkour_plugins(tmp_path, monkeypatch):
    monkeypatch.setenv("PARKOUR_PLUGINS", "no_such_plugin_module")
    with pytest.raises(PipelineError, match="PARKOUR_PLUGINS: cannot import plugin 'no_such_plugin_module'"):
        load_pipeline(write(tmp_path, GOOD))


class AnyConfig(StageConfig):
    """Stand-in for a real stage config that does not exist yet: accepts any fields."""

    model_config = ConfigDict(frozen=True, extra="allow")


def real_or_stand_in_configs(monkeypatch) -> None:
    for kind in ("expert", "distill", "finetune", "evaluate"):
        try:
            config_class(kind)
        except ImportError:
            monkeypatch.setitem(STAGE_KINDS, kind, (STAGE_KINDS[kind][0], f"{__name__}:AnyConfig"))


@pytest.mark.parametrize("name", ["full", "quickstart", "smoke", "down_stones", "gpu"])
def test_shipped_pipelines_form_valid_dags(name, monkeypatch):
    """Shipped pipelines use the real kinds, validated by their real configs where those exist (a permissive
    stand-in otherwise, so references, inputs and the DAG are still checked)."""
    real_or_stand_in_configs(monkeypatch)
    p = load_pipeline((FIXTURES if name == "smoke" else PIPELINES) / f"{name}.yaml")
    experts = {next(iter(p.stages[s].raw_config["terrains"])): p.stages[s] for s in p.order
               if p.stages[s].kind == "expert"}
    assert len(experts) == (3 if name == "smoke" else 9)
    assert experts["low_wall"].upstream() == [experts["climb"].id]  # low wall starts from climb
    distill = next(s for s in p.stages.values() if s.kind == "distill")
    assert {r.stage for r in distill.inputs["experts"]} == {e.id for e in experts.values()}
    finetunes = [p.stages[s] for s in p.order if p.stages[s].kind == "finetune"]
    assert finetunes[0].upstream() == [distill.id]
    assert "parkour_line" in finetunes[0].raw_config["terrains"]
    assert any(p.stages[s].kind == "evaluate" for s in p.order)
    if name == "down_stones":
        assert len(finetunes) == 2 and finetunes[1].upstream() == [finetunes[0].id]
        assert finetunes[1].raw_config["terrains"]["climb_down_stones"] == pytest.approx(0.03)


def test_down_stones_is_full_plus_the_add_terrain_entries(monkeypatch):
    from orchestrator.extend import new_entries

    real_or_stand_in_configs(monkeypatch)
    full, ds = load_pipeline(PIPELINES / "full.yaml"), load_pipeline(PIPELINES / "down_stones.yaml")
    assert ds.order[:len(full.order)] == full.order
    for sid in full.order:
        assert ds.stages[sid].config == full.stages[sid].config and ds.stages[sid].inputs == full.stages[sid].inputs
    extra = {s: ds.stages[s] for s in ds.order[len(full.order):]}
    expected = new_entries(full, "climb_down_stones", 0.03)
    assert list(extra) == list(expected)
    for sid, entry in expected.items():
        assert extra[sid].raw_config == entry["config"]


def test_gpu_is_full_on_the_gpu(monkeypatch):
    """pipelines/gpu.yaml: full.yaml's stages and settings, with the physics and the policies on a CUDA GPU."""
    real_or_stand_in_configs(monkeypatch)
    full, gpu = load_pipeline(PIPELINES / "full.yaml"), load_pipeline(PIPELINES / "gpu.yaml")
    assert gpu.order == full.order
    for sid in full.order:
        ours, theirs = gpu.stages[sid], full.stages[sid]
        assert ours.kind == theirs.kind and ours.inputs == theirs.inputs and ours.raw_config == theirs.raw_config
        assert ours.config.env.given() == {**theirs.config.env.given(), "backend": "warp", "device": "cuda"}
        gpu_only = {"env"} | ({"num_envs", "max_envs"} if ours.kind == "evaluate" else set())
        assert ours.config.model_dump(exclude=gpu_only) == theirs.config.model_dump(exclude=gpu_only), sid
        if ours.kind != "evaluate":
            assert ours.config.num_envs == theirs.config.num_envs == 4096


def test_unknown_terrain_is_a_load_error(tmp_path, monkeypatch):
    pytest.importorskip("terrains.catalogue")
    real_or_stand_in_configs(monkeypatch)
    path = write(tmp_path, """\
        stages:
          expert_walk:
            kind: expert
            config:
              terrains: {wlak: 1.0}
        """)
    with pytest.raises(PipelineError) as err:
        load_pipeline(path)
    assert str(err.value).startswith(f"{path}:5: stages.expert_walk.config.terrains: unknown terrain 'wlak'")


def test_laptop_pipeline_keeps_each_obstacle_on_its_laptop_range():
    p = load_pipeline(EXPERIMENTS / "laptop" / "pipeline.yaml")
    experts = {next(iter(p.stages[s].config.terrains)): p.stages[s] for s in p.order if p.stages[s].kind == "expert"}
    assert set(experts) == {"walk", "climb", "jump", "tables"}  # walk: expert_walk_tuned
    assert p.stages["expert_walk"].kind == "import" and experts["walk"].upstream() == ["expert_walk"]
    for name in ("climb", "jump", "tables"):
        assert experts[name].upstream() == ["expert_walk"]
        top = experts[name].config.env_config().difficulty_ranges[name][1]
        assert top == p.stages["evaluate"].config.difficulty_of(name) < 1.0
    assert p.stages["evaluate"].config.difficulty_of("walk") == 0.9
    distill = p.stages["distill"].config.env_config({"walk": 1.0, "climb": 1.0})
    assert distill.difficulty_ranges["climb"] == (0.0, 0.3) and distill.pd_stiffness == 150.0


def test_laptop_walk_pipeline_is_what_the_committed_walk_expert_came_from():
    import json

    from stages.settings import PPOSettings

    p = load_pipeline(EXPERIMENTS / "laptop_walk" / "pipeline.yaml")
    assert p.stages["expert_walk_continued"].upstream() == ["expert_walk"]
    lineage = json.loads((ROOT / "checkpoints" / "lt_expert_walk" / "lineage.json").read_text())
    assert [r["stage_id"] for r in lineage] == ["lt_expert_walk_continued", "expert_walk"]
    for record, sid in zip(lineage, ("expert_walk_continued", "expert_walk")):
        config = p.stages[sid].config.model_dump(mode="json")
        for key in ("iterations", "num_envs", "env", "ppo", "seed"):
            mine = config[key]
            if key == "ppo":  # settings added since (at their defaults) are not in the older record
                assert all(mine[k] == PPOSettings.model_fields[k].default for k in set(mine) - set(record["config"][key]))
                mine = {k: v for k, v in mine.items() if k in record["config"][key]}
            assert record["config"][key] == mine, (sid, key)


def test_demo_starts_from_committed_checkpoints_of_at_most_5_mb():
    import json

    p = load_pipeline(PIPELINES / "demo.yaml")
    imports = [p.stages[s] for s in p.order if p.stages[s].kind == "import"]
    assert len(imports) >= 4
    for st in imports:
        path = Path(st.config.path)
        assert path.parent == PIPELINES.parent / "checkpoints"
        assert sum(f.stat().st_size for f in path.iterdir()) <= 5 * 2 ** 20, path
        lineage = json.loads((path / "lineage.json").read_text())
        assert lineage[0]["ref"].startswith(path.name) and lineage[0]["content_key"]
    kinds = [p.stages[s].kind for s in p.order]
    assert {"distill", "finetune", "evaluate"} <= set(kinds)


def retired_checkpoints() -> dict[str, str]:
    """experiments/README.md's table of checkpoints that left the tree: name -> the commit that last held it."""
    import re

    index = (EXPERIMENTS / "README.md").read_text().split("## Retired checkpoints", 1)[1]
    return dict(re.findall(r"^\| `(\w+)` \|.*\| `([0-9a-f]{7,40})` \|$", index, re.M))


@pytest.mark.parametrize("path", sorted(EXPERIMENTS.glob("*/pipeline.yaml")), ids=lambda p: p.parent.name)
def test_experiment_pipelines_still_load(path):
    """The pipelines that made the committed checkpoints keep loading from experiments/: their imports resolve, or
    one names a retired checkpoint, which experiments/README.md lists with the commit to restore it from."""
    import yaml

    stages = yaml.safe_load(path.read_text())["stages"].values()
    imported = [(path.parent / s["config"]["path"]).resolve() for s in stages if s.get("kind") == "import"]
    missing = sorted({p.name for p in imported if not p.exists()})
    if missing:
        assert set(missing) <= set(retired_checkpoints()), missing
        with pytest.raises(PipelineError, match="|".join(missing)):
            load_pipeline(path)
        return
    p = load_pipeline(path)
    for st in (p.stages[s] for s in p.order if p.stages[s].kind == "import"):
        assert Path(st.config.path).parent == ROOT / "checkpoints", (st.id, st.config.path)


def test_retired_checkpoints_are_gone_and_their_commit_holds_them():
    import subprocess

    retired = retired_checkpoints()
    assert len(retired) >= 17
    for name, commit in retired.items():
        assert not (ROOT / "checkpoints" / name).exists(), name
    name, commit = sorted(retired.items())[0]
    git = ["git", "-C", str(ROOT), "cat-file", "-e"]
    if subprocess.run([*git, f"{commit}^{{commit}}"], capture_output=True).returncode:
        pytest.skip(f"commit {commit} is not in this clone's history (a shallow clone or a source archive)")
    assert subprocess.run([*git, f"{commit}:checkpoints/{name}/lineage.json"]).returncode == 0, (name, commit)


def test_every_committed_checkpoint_is_indexed_in_experiments_readme():
    index = (EXPERIMENTS / "README.md").read_text()
    for d in sorted((ROOT / "checkpoints").iterdir()):
        if d.is_dir():
            assert f"`{d.name}`" in index, d.name
