"""Packed checkpoints: `registry pack` writes an artifact's files with its lineage, a pipeline's `import` stage
registers them again (in another store) and downstream stages train from them; `--stage` runs a sub-pipeline."""

from __future__ import annotations

import json
import shutil
import textwrap
from pathlib import Path

import pytest
from test_stage_evaluate import tiny_expert
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.engine import Engine
from orchestrator.errors import PipelineError
from orchestrator.loader import load_pipeline
from registry import Registry
from registry.contract import bytes_digest
from registry.pack import pack
from stages.artifacts import dir_digest
from stages.base import StageOutput

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def expert_dir(tmp_path_factory) -> Path:
    return tiny_expert(tmp_path_factory.mktemp("import"))


def register(name: str, path: Path, parents=()) -> None:
    Registry().register(name=name, output=StageOutput(kind="expert", path=path, terrains=("walk",)),
                        content_key=f"key-{name}", digest=dir_digest(path), parents=list(parents),
                        config={"iterations": 1}, stage_kind="expert", stage_id=name, pipeline="origin")


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))
    return path


def test_pack_then_import_keeps_the_lineage_and_feeds_a_later_stage(tmp_path, store_home, monkeypatch,
                                                                    expert_dir, _mlflow_template):
    register("walk", expert_dir)
    registry = Registry()
    register("climb", expert_dir, parents=[registry.resolve("walk@v1")])
    packed = pack(Registry(), "climb@v1", tmp_path / "repo" / "checkpoints" / "climb")
    lineage = json.loads((packed / "lineage.json").read_text())
    assert [r["ref"] for r in lineage] == ["climb@v1", "walk@v1"]
    assert lineage[0]["parents"] == ["walk@v1"] and lineage[0]["config"] == {"iterations": 1}
    assert (packed / "policy.pt").read_bytes() == (expert_dir / "policy.pt").read_bytes()

    # another machine: a fresh store, the pipeline next to the checkpoints (relative path), run from elsewhere
    other = tmp_path / "other_home"
    other.mkdir()
    shutil.copyfile(_mlflow_template, other / "mlflow.db")  # an empty, initialised MLflow store
    monkeypatch.setenv("PARKOUR_HOME", str(other))
    pipeline = write(tmp_path / "repo" / "pipelines" / "demo.yaml", """\
        stages:
          climb: {kind: import, config: {path: ../checkpoints/climb}}
          evaluate:
            kind: evaluate
            inputs: {policies: ["${climb}"]}
            config: {terrains: [walk], episodes: 2, num_envs: 2, tiles: 1}
        """)
    monkeypatch.chdir(tmp_path)
    report = Engine(load_pipeline(pipeline), Registry()).run()
    assert report.ok, [o.error for o in report.stages]
    rec = Registry().resolve("climb@v1")
    assert rec.kind == "expert" and rec.stage_kind == "import" and rec.terrains == ("walk",)
    assert rec.metadata["origin"] == "climb@v1" and rec.metadata["lineage"] == ["climb@v1", "walk@v1"]
    assert Registry().resolve("evaluate@v1").parents == ("climb@v1",)
    again = Engine(load_pipeline(pipeline), Registry()).run()
    assert {o.status for o in again.stages} == {"cached"}

    # a pack of the imported artifact still reaches the runs that trained it
    repacked = pack(Registry(), "climb@v1", tmp_path / "repack")
    assert [r["ref"] for r in json.loads((repacked / "lineage.json").read_text())][:3] == \
        ["climb@v1", "climb@v1", "walk@v1"]


def test_import_refuses_changed_or_missing_files(tmp_path, store_home, expert_dir):
    register("walk", expert_dir)
    packed = pack(Registry(), "walk", tmp_path / "ck" / "walk")
    digest = bytes_digest(packed)  # what a pipeline pins: the packed bytes
    ok = write(tmp_path / "ok.yaml", f"stages:\n  w: {{kind: import, config: {{path: ck/walk, digest: {digest[:12]}}}}}\n")
    load_pipeline(ok)
    (packed / "curves.csv").write_text("changed\n")
    with pytest.raises(PipelineError, match=r"ok\.yaml.*files changed"):
        load_pipeline(ok)
    missing = write(tmp_path / "missing.yaml", "stages:\n  w: {kind: import, config: {path: nowhere}}\n")
    with pytest.raises(PipelineError, match=r"missing\.yaml.*stages\.w\.config\.path.*no policy\.pt"):
        load_pipeline(missing)
    (packed / "lineage.json").unlink()
    nokind = write(tmp_path / "nokind.yaml", "stages:\n  w: {kind: import, config: {path: ck/walk}}\n")
    with pytest.raises(PipelineError, match="set `kind`"):
        load_pipeline(nokind)
    assert load_pipeline(write(tmp_path / "kind.yaml", "stages:\n  w: {kind: import, config: {path: ck/walk, "
                                                       "kind: expert}}\n")).stages["w"].config.kind == "expert"
    for kind in ("hierarchical", "vae"):  # the baselines' kinds are policies too: a packed one imports
        y = write(tmp_path / f"{kind}.yaml", f"stages:\n  w: {{kind: import, config: {{path: ck/walk, kind: {kind}}}}}\n")
        assert load_pipeline(y).stages["w"].config.kind == kind


def test_pack_refuses_non_policies_and_foreign_directories(tmp_path, store_home, expert_dir):
    register("walk", expert_dir)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    with pytest.raises(ValueError, match="not written by `registry pack`"):
        pack(Registry(), "walk", tmp_path / "mine")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    result = CliRunner().invoke(app, ["registry", "pack", "walk", str(tmp_path / "p")])
    assert result.exit_code == 0, result.output
    assert "walk -> " in result.output and (tmp_path / "p" / "lineage.json").is_file()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".p.")]  # no temp dir left behind


def test_policy_only_pack_keeps_what_evaluation_needs(tmp_path, store_home, expert_dir):
    import torch

    from stages.policy import read_policy

    register("walk", expert_dir)
    small = pack(Registry(), "walk", tmp_path / "small", policy_only=True)
    ckpt = torch.load(small / "policy.pt", weights_only=False)
    assert set(ckpt) == {"actor_state_dict", "infos", "iter"}
    assert (small / "policy.pt").stat().st_size < (expert_dir / "policy.pt").stat().st_size
    assert json.loads((small / "lineage.json").read_text())[0]["packed"] == "policy only"
    art = read_policy(small)
    torch.testing.assert_close(art.state_dict["mlp.0.weight"],
                               torch.load(expert_dir / "policy.pt", weights_only=False)["actor_state_dict"]["mlp.0.weight"])


CHAIN = """\
stages:
  a: {kind: t_expert, config: {value: 1}}
  b: {kind: t_expert, config: {value: 2}, inputs: {init_from: "${a}"}}
  c: {kind: t_expert, config: {value: 3}}
  d: {kind: t_distill, inputs: {experts: ["${b}", "${c}"]}}
"""


def test_stage_option_runs_only_what_the_targets_need(tmp_path, store_home, monkeypatch):
    import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds

    monkeypatch.setenv("PARKOUR_CODE_VERSION", "import-tests")
    path = write(tmp_path / "p.yaml", CHAIN)
    sub = load_pipeline(path).only({"b"})
    assert sub.order == ["a", "b"]
    assert load_pipeline(path).only({"d"}).order == ["a", "b", "c", "d"]
    result = CliRunner().invoke(app, ["pipeline", "run", str(path), "--stage", "b", "--json"])
    assert result.exit_code == 0, result.output
    assert [s["id"] for s in json.loads(result.output)["stages"]] == ["a", "b"]
    result = CliRunner().invoke(app, ["pipeline", "plan", str(path), "--stage", "nope"])
    assert result.exit_code == 2 and "--stage: no stage nope" in result.output
