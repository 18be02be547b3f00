"""The registry on MLflow 3: versions, aliases, lineage and runs that a plain MlflowClient sees; the CLI on top."""

from __future__ import annotations

import json
import shutil
import sys
import textwrap
from pathlib import Path

import pytest
import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.engine import Engine
from orchestrator.loader import load_pipeline
from orchestrator.plan import plan
from registry import Registry, RegistryError, parse_ref
from registry.refs import Ref, check_alias

CHAIN = """\
name: chain
stages:
  expert_walk: {kind: t_expert, config: {value: 1}}
  expert_climb: {kind: t_expert, config: {value: 2}}
  expert_low_wall: {kind: t_expert, config: {value: 3}, inputs: {init_from: "${expert_climb}"}}
  distill: {kind: t_distill, inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_low_wall}"]}}
  finetune: {kind: t_finetune, inputs: {start: "${distill}"}}
  evaluate: {kind: t_eval, inputs: {policies: ["${distill}", "${finetune}"]}}
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory, _mlflow_template):
    """One populated store for the module (read mostly; tests that write use their own aliases)."""
    root = tmp_path_factory.mktemp("registry")
    (root / "home").mkdir()
    shutil.copyfile(_mlflow_template, root / "home" / "mlflow.db")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PARKOUR_HOME", str(root / "home"))
        mp.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")
        mp.delenv("PARKOUR_TRACKING_URI", raising=False)
        (root / "chain.yaml").write_text(CHAIN)
        report = Engine(load_pipeline(root / "chain.yaml"), Registry()).run()
        assert report.ok, report.to_json()
        yield Registry(), root / "home", root / "chain.yaml"


def invoke(home, *args):
    return CliRunner().invoke(app, list(args), env={"PARKOUR_HOME": str(home), "PARKOUR_CODE_VERSION":
                                                    "orchestrator-tests"})


def test_plain_mlflow_client_sees_versions_aliases_lineage_and_runs(store):
    import mlflow

    reg, home, _ = store
    reg.promote("finetune@v1", "champion")
    client = mlflow.MlflowClient(tracking_uri=f"sqlite:///{home / 'mlflow.db'}")
    names = sorted(m.name for m in client.search_registered_models())
    assert names == ["distill", "evaluate", "expert_climb", "expert_low_wall", "expert_walk", "finetune"]
    mv = client.get_model_version_by_alias("finetune", "champion")
    assert int(mv.version) == 1 and mv.tags["kind"] == "finetuned" and json.loads(mv.tags["parents"]) == ["distill@v1"]
    assert mv.tags["content_key"] == reg.resolve("finetune@champion").content_key
    model = client.get_logged_model(mv.source.removeprefix("models:/"))
    assert model.status.to_proto() == mlflow.entities.LoggedModelStatus.READY.to_proto()
    assert {m.key for m in model.metrics} >= {"final_reward", "success_rate"}  # success_rate: from `evaluate`
    # one run per stage nested under the pipeline run, with the stage's curves; lineage mirrored as model inputs
    stage_run = client.get_run(mv.run_id)
    parent = client.get_run(stage_run.data.tags["mlflow.parentRunId"])
    assert parent.info.run_name == "chain" and stage_run.info.run_name == "finetune"
    assert [m.step for m in client.get_metric_history(mv.run_id, "reward")] == [0, 1, 2]
    distill_model = reg.resolve("distill@v1").model_id
    assert [i.model_id for i in stage_run.inputs.model_inputs] == [distill_model]


def test_lineage_of_finetuned_lists_foundation_and_every_expert(store):
    reg, home, _ = store
    tree = reg.lineage("finetune@latest")

    def walk(node):
        yield node
        for p in node["parents"]:
            yield from walk(p)

    nodes = list(walk(tree))
    assert tree["kind"] == "finetuned" and [p["kind"] for p in tree["parents"]] == ["foundation"]
    experts = {n["name"] for n in nodes if n["kind"] == "expert"}
    assert experts == {"expert_walk", "expert_climb", "expert_low_wall"}
    low_wall = next(n for n in nodes if n["name"] == "expert_low_wall")
    assert [p["ref"] for p in low_wall["parents"]] == ["expert_climb@v1"]  # initialised from climb
    result = invoke(home, "registry", "lineage", "finetune", "--json")
    assert result.exit_code == 0 and json.loads(result.stdout) == tree


def test_registry_cli_list_show_promote(store):
    reg, home, _ = store
    rows = json.loads(invoke(home, "registry", "list", "--json").stdout)
    assert {r["name"] for r in rows} == {"distill", "evaluate", "expert_climb", "expert_low_wall", "expert_walk",
                                         "finetune"}
    assert set(rows[0]) >= {"name", "version", "kind", "aliases", "parents", "content_key", "metrics"}
    experts = json.loads(invoke(home, "registry", "list", "--kind", "expert", "--json").stdout)
    assert {r["kind"] for r in experts} == {"expert"} and len(experts) == 3
    shown = json.loads(invoke(home, "registry", "show", "distill@v1", "--json").stdout)
    assert shown["parents"] == ["expert_walk@v1", "expert_climb@v1", "expert_low_wall@v1"]
    assert shown["metrics"]["success_rate"] == pytest.approx(0.9)  # attached by the evaluation stage
    result = invoke(home, "registry", "promote", "distill@v1", "best_depth")
    assert result.exit_code == 0 and "distill@best_depth -> v1" in result.stdout
    assert reg.resolve("distill@best_depth").version == 1
    for bad in ("latest", "v2", "no spaces"):
        result = invoke(home, "registry", "promote", "distill@v1", bad)
        assert result.exit_code == 2 and len(result.stderr.strip().splitlines()) == 1
    missing = invoke(home, "registry", "show", "nothing@v1")
    assert missing.exit_code == 2 and "no artifact nothing@v1; known names: distill" in missing.stderr


def test_export_checks_kind_and_needs_stages_export(store, monkeypatch):
    _, home, _ = store
    result = invoke(home, "registry", "export", "evaluate@v1", "--format", "onnx")
    assert result.exit_code == 2 and "is a evaluation artifact; only policies" in result.stderr
    assert invoke(home, "registry", "export", "finetune", "--format", "tflite").exit_code == 2
    monkeypatch.setitem(sys.modules, "stages.export", None)  # as if the export module were not installed
    result = invoke(home, "registry", "export", "finetune", "--format", "onnx")
    assert result.exit_code == 2 and "policy export is not available" in result.stderr


def test_refs():
    assert parse_ref("expert_walk@v3") == Ref("expert_walk", version=3)
    assert parse_ref("qs_distill@champion") == Ref("qs_distill", alias="champion")
    assert parse_ref("finetune", allow_bare=True) == Ref("finetune", alias="latest")
    for bad in ("finetune", "a@", "@v1", "a@b@c", "a b@v1"):
        with pytest.raises(ValueError):
            parse_ref(bad)
    assert check_alias("champion") == "champion"
    for reserved in ("latest", "LATEST", "v7"):
        with pytest.raises(ValueError, match="reserved"):
            check_alias(reserved)


def test_shared_tracking_server_serves_another_machines_artifacts(tmp_path, monkeypatch):
    """Two homes (two machines) on one tracking store: the second finds the first's artifact by content key."""
    monkeypatch.chdir(tmp_path)  # a bare SQLite tracking URI puts MLflow's artifacts under ./mlruns
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")
    monkeypatch.setenv("PARKOUR_TRACKING_URI", f"sqlite:///{tmp_path / 'shared.db'}")
    path = tmp_path / "p.yaml"
    path.write_text(textwrap.dedent("""\
        stages:
          expert: {kind: t_expert, config: {value: 5}}
        """))
    monkeypatch.setenv("PARKOUR_HOME", str(tmp_path / "machine_a"))
    assert Engine(load_pipeline(path), Registry()).run().ok
    monkeypatch.setenv("PARKOUR_HOME", str(tmp_path / "machine_b"))
    reg_b = Registry()
    assert [r.status for r in plan(load_pipeline(path), reg_b)] == ["cached"]
    rec = reg_b.resolve("expert@latest")
    assert json.loads((Path(rec.path) / "policy.json").read_text())["value"] == 5
    with pytest.raises(RegistryError, match="no artifact expert@v9"):
        reg_b.resolve("expert@v9")


def test_registry_ui_serves_the_embedded_store(store):
    """`parkour registry ui` starts MLflow's server on the store: its REST API lists our registered models."""
    import os
    import socket
    import subprocess
    import time
    import urllib.request

    _, home, _ = store
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {**os.environ, "PARKOUR_HOME": str(home), "PARKOUR_CODE_VERSION": "orchestrator-tests"}
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "registry", "ui", "--port", str(port)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}/api/2.0/mlflow/registered-models/search?max_results=100"
    try:
        deadline, names = time.monotonic() + 90, None
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                with urllib.request.urlopen(url, timeout=2) as r:
                    names = {m["name"] for m in json.load(r).get("registered_models", [])}
                break
            except OSError:
                time.sleep(0.5)
        assert names is not None, proc.stdout.read1().decode() if proc.poll() is not None else "no answer in 90 s"
        assert {"expert_walk", "distill", "finetune"} <= names
    finally:
        os.killpg(proc.pid, 15)
        proc.wait(timeout=30)
