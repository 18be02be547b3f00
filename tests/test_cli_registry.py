"""`parkour registry list|show|lineage|ui` and `parkour --version` as a user reads them: at 80 columns and piped, full
refs, success per terrain, pasteable paths, the lineage of an imported checkpoint, a UI server that stops with it."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from test_stage_evaluate import tiny_expert
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.engine import Engine
from orchestrator.loader import load_pipeline
from orchestrator.registry_view import recorded_tree
from registry import Registry
from registry.contract import dir_digest, read_lineage
from registry.pack import pack
from stages.base import StageOutput

pytestmark = pytest.mark.usefixtures("one_torch_thread")

LONG = "demo_expert_walk_upper_limits_long"
REPO = Path(__file__).resolve().parents[1]


def _register(name: str, kind: str, path: Path, metrics: dict, parents=(), metadata=None, terrains=("walk",)):
    return Registry().register(name=name, output=StageOutput(kind=kind, path=path, terrains=terrains,
                                                             metrics=metrics, metadata=metadata or {}),
                               content_key=f"key-{name}", digest=dir_digest(path), parents=list(parents),
                               config={"iterations": 1}, stage_kind=kind, stage_id=name, pipeline="origin")


@pytest.fixture(scope="module")
def stores(tmp_path_factory, _mlflow_template):
    """Store A: two experts, a student from them, its evaluation; the student packed; store B imports the pack."""
    root = tmp_path_factory.mktemp("cli_registry")
    expert = tiny_expert(root)
    homes = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("PARKOUR_TRACKING_URI", raising=False)
        for name in ("a", "b"):
            (root / name).mkdir()
            shutil.copyfile(_mlflow_template, root / name / "mlflow.db")
            homes[name] = root / name
        mp.setenv("PARKOUR_HOME", str(homes["a"]))
        walk = _register(LONG, "expert", expert, {"success_walk": 0.69, "success": 0.69, "final_reward": 1.5})
        climb = _register("demo_expert_climb", "expert", expert, {"success_climb": 0.16, "success": 0.16},
                          terrains=("climb",))
        _register("demo_expert_jump", "expert", expert, {"eval_success_jump": 1.0, "eval_success_walk": 0.05},
                  terrains=("jump",))  # as imported: no training metrics, the rates of its last evaluation
        student = _register("demo_distill", "foundation", expert,
                            {"success_walk": 0.5, "success_climb": 0.25, "success": 0.375}, parents=[walk, climb],
                            terrains=("walk", "climb"))
        matrix = root / "matrix"
        matrix.mkdir()
        (matrix / "matrix.md").write_text("| |\n")
        _register("demo_evaluate", "evaluation", matrix,
                  {"success/expert/walk": 0.75, "success/expert/climb": 0.0, "success/distill/walk": 0.5,
                   "success/distill/climb": 0.125}, parents=[walk, student], terrains=("walk", "climb"),
                  metadata={"labels": {"expert": walk.ref, "distill": student.ref}})
        packed = pack(Registry(), "demo_distill@v1", root / "repo" / "checkpoints" / "demo_distill")
        pipeline = root / "repo" / "import.yaml"
        pipeline.write_text("stages:\n  distill_start: {kind: import, config: {path: checkpoints/demo_distill}}\n")
        mp.setenv("PARKOUR_HOME", str(homes["b"]))
        mp.chdir(root / "repo")
        report = Engine(load_pipeline(pipeline), Registry()).run()
        assert report.ok, report.to_json()
    return homes, packed


def cli(home: Path, *args: str, columns: int = 80):
    """The CLI as a pipe sees it (CliRunner's output is not a terminal), at `columns` columns."""
    return CliRunner().invoke(app, list(args), env={"PARKOUR_HOME": str(home), "COLUMNS": str(columns)})


def test_list_at_80_columns_keeps_full_refs_and_shows_success_per_terrain(stores):
    homes, _ = stores
    result = cli(homes["a"], "registry", "list")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert all(len(ln) <= 80 for ln in lines), result.stdout
    assert "…" not in result.stdout and "(+" not in result.stdout
    row = next(ln for ln in lines if ln.startswith(f"{LONG}@v1 "))
    assert "expert" in row and "walk=69%" in row
    distill = lines.index(next(ln for ln in lines if ln.startswith("demo_distill@v1 ")))
    assert "train: walk=50% climb=25%" in " ".join(" ".join(lines[distill:distill + 2]).split())
    jump = lines.index(next(ln for ln in lines if ln.startswith("demo_expert_jump@v1 ")))
    assert "evaluated: jump=100% walk=5%" in " ".join(" ".join(lines[jump:jump + 2]).split())
    assert "matrix 2x2, mean 34%" in " ".join(result.stdout.split())  # policies x terrains
    wide = cli(homes["a"], "registry", "list", "--wide")
    row = next(ln for ln in wide.stdout.splitlines() if ln.startswith("demo_distill@v1 "))
    assert f"{LONG}@v1, demo_expert_climb@v1" in row and "key-demo_dis " in row  # parents, content key prefix
    row = next(ln for ln in wide.stdout.splitlines() if ln.startswith(f"{LONG}@v1 "))
    assert "final_reward=1.5" in row


def test_list_kind_filters_and_an_unknown_kind_is_an_error(stores):
    homes, _ = stores
    experts = cli(homes["a"], "registry", "list", "--kind", "expert")
    refs = [ln.split()[0] for ln in experts.stdout.splitlines()[1:] if not ln.startswith(" ")]  # not folded lines
    assert experts.exit_code == 0 and sorted(refs) == ["demo_expert_climb@v1", "demo_expert_jump@v1", f"{LONG}@v1"]
    bad = cli(homes["a"], "registry", "list", "--kind", "experts")
    assert bad.exit_code == 2 and bad.stdout == ""
    assert bad.stderr.strip().splitlines() == ["error: --kind: unknown kind 'experts'; known kinds: expert, "
                                               "foundation, finetuned, evaluation, hierarchical, vae, dataset"]
    none = cli(homes["a"], "registry", "list", "--kind", "finetuned")
    assert none.exit_code == 0 and none.stdout.startswith("no finetuned artifacts in the registry at ")


def test_show_keeps_paths_whole_and_prints_the_success_matrix(stores):
    homes, _ = stores
    rec = Registry(homes["a"]).resolve("demo_distill@v1")
    shown = cli(homes["a"], "registry", "show", "demo_distill@v1", columns=40)
    assert shown.exit_code == 0, shown.output
    assert f"path: {rec.path}\n" in shown.stdout  # one line at any width: pasteable
    assert re.search(r"walk\s+50%", shown.stdout) and re.search(r"climb\s+25%", shown.stdout)
    ev = cli(homes["a"], "registry", "show", "demo_evaluate@v1", columns=30)  # narrower than the matrix
    header = next(ln for ln in ev.stdout.splitlines() if re.match(r"\s*policy\s+walk\s+climb\s*$", ln))
    assert header
    assert re.search(rf"expert \({LONG}@v1\)\s+75%\s+0%", ev.stdout)
    assert re.search(r"distill \(demo_distill@v1\)\s+50%\s+12%", ev.stdout)


def test_lineage_follows_an_imported_checkpoint_to_its_recorded_ancestors(stores):
    homes, packed = stores
    result = cli(homes["b"], "registry", "lineage", "distill_start")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].startswith("distill_start@v1  foundation  imported from ")
    assert any(ln.endswith("demo_distill@v1  foundation") for ln in lines)
    assert any(f"{LONG}@v1  expert" in ln for ln in lines) and any("demo_expert_climb@v1" in ln for ln in lines)
    tree = json.loads(cli(homes["b"], "registry", "lineage", "distill_start", "--json").stdout)
    [origin] = tree["parents"]
    assert origin["ref"] == "demo_distill@v1" and origin["recorded"] is True
    assert [p["ref"] for p in origin["parents"]] == [f"{LONG}@v1", "demo_expert_climb@v1"]
    assert read_lineage(packed)[0]["ref"] == "demo_distill@v1"


def test_recorded_tree_of_a_committed_checkpoint_reaches_its_first_runs():
    """A committed pack whose experts were imported themselves: each import's history is under it."""
    records = read_lineage(REPO / "checkpoints" / "lt_finetune_std10")
    tree = recorded_tree(records)

    def chain(node, ref):
        if node["ref"] == ref:
            return [ref]
        for p in node["parents"]:
            found = chain(p, ref)
            if found:
                return [node["ref"], *found]
        return []

    assert chain(tree, "lt_expert_walk@v2") == [
        "lt_finetune_std10@v1", "lt_distill6_det_start@v1", "lt_distill6_det@v1", "lt_walk_start@v1",
        "lt_expert_walk_tuned@v1", "lt_expert_walk@v1", "lt_expert_walk_continued@v1", "lt_expert_walk@v2"]
    assert chain(tree, "lt_expert_jump@v1")[-3:] == ["lt_expert_jump2@v1", "lt_jump_start@v1", "lt_expert_jump@v1"]


def test_version_and_flags_shown_as_flags():
    result = CliRunner().invoke(app, ["--version"])
    assert result.exit_code == 0 and re.fullmatch(r"parkour \d+\.\d+\S*\n", result.stdout)
    helptext = CliRunner().invoke(app, ["pipeline", "run", "--help"], env={"COLUMNS": "100"}).stdout
    assert re.search(r"--dry-run\s+Print the plan", helptext) and "<bool>" not in helptext


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.parametrize("sig", [signal.SIGTERM, pytest.param(signal.SIGINT, marks=pytest.mark.slow)])
def test_registry_ui_prints_its_url_serves_and_stops_with_its_server(stores, sig):
    homes, _ = stores
    port = _free_port()
    env = {**os.environ, "PARKOUR_HOME": str(homes["a"])}
    env.pop("PARKOUR_TRACKING_URI", None)
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "registry", "ui", "--port", str(port)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        first = proc.stdout.readline()
        assert f"http://127.0.0.1:{port}" in first
        deadline, status = time.monotonic() + 120, None
        while time.monotonic() < deadline and proc.poll() is None and status is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/2.0/mlflow/registered-models/search",
                                            timeout=2) as r:
                    status, names = r.status, {m["name"] for m in json.load(r)["registered_models"]}
            except OSError:
                time.sleep(0.5)
        assert status == 200 and "demo_distill" in names
        proc.send_signal(sig)  # to the command alone, as `kill` does: its server must go with it
        proc.wait(timeout=15)
        deadline = time.monotonic() + 5
        while _port_open(port) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _port_open(port), f"port {port} still served after {sig.name}"
        assert proc.returncode == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def test_registry_ui_on_a_port_in_use_is_one_line(stores):
    homes, _ = stores
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        result = cli(homes["a"], "registry", "ui", "--port", str(port))
    assert result.exit_code == 2 and len(result.stderr.strip().splitlines()) == 1
    assert f"127.0.0.1:{port} is in use" in result.stderr


def test_a_students_evaluated_and_training_rates_are_labelled_apart(store_home, tmp_path):
    """demo_distill's training success (a few sampled-action roll-outs) read as walk=50 % under the same heading as
    the 10 % its evaluation measured: each figure now says where it comes from, in `list` and in `show`."""
    rec = _register("demo_distill", "foundation", tiny_expert(tmp_path), {"success_walk": 0.5})
    Registry().attach_metrics(rec.ref, {"eval_success_walk": 0.1})
    listed = cli(store_home, "registry", "list", columns=120)
    row = next(ln for ln in listed.stdout.splitlines() if ln.startswith("demo_distill@v1 "))
    assert "evaluated: walk=10%  train: walk=50%" in row, listed.stdout
    shown = cli(store_home, "registry", "show", "demo_distill@v1", columns=120)
    assert re.search(r"terrain\s+evaluated\s+in training\n\s+walk\s+10%\s+50%", shown.stdout), shown.stdout
