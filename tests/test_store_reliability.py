"""The store: it moves, it verifies what it hands out, and an artifact's identity ignores how fast the machine was."""

from __future__ import annotations

import csv
import shutil
import textwrap
from pathlib import Path

import pytest
import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.engine import Engine
from orchestrator.loader import load_pipeline
from orchestrator.plan import plan
from registry import Registry
from registry.contract import dir_digest

CHAIN = """\
stages:
  expert_a: {kind: t_expert, config: {value: 1}}
  finetune: {kind: t_finetune, inputs: {start: "${expert_a}"}}
"""


@pytest.fixture(autouse=True)
def pinned_code_version(monkeypatch):
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")


def write(tmp_path: Path, text: str, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def statuses(rows) -> dict[str, str]:
    return {r.id: r.status for r in rows}


def invoke(home: Path, *args):
    return CliRunner().invoke(app, list(args), env={"PARKOUR_HOME": str(home),
                                                    "PARKOUR_CODE_VERSION": "orchestrator-tests"})


def test_a_moved_store_stays_cached_and_writes_where_it_now_is(tmp_path, store_home, monkeypatch):
    path = write(tmp_path, CHAIN)
    assert Engine(load_pipeline(path), Registry()).run().ok
    moved = tmp_path / "elsewhere" / "home"
    moved.parent.mkdir()
    shutil.move(store_home, moved)
    monkeypatch.setenv("PARKOUR_HOME", str(moved))
    assert statuses(plan(load_pipeline(path), Registry())) == {"expert_a": "cached", "finetune": "cached"}
    rec = Registry().resolve("expert_a@latest")
    assert Path(rec.path).is_relative_to(moved) and (Path(rec.path) / "policy.json").is_file()

    # a consumer reads the moved files; a forced rerun registers under the new home, never recreating the old one
    longer = write(tmp_path, CHAIN + '  again: {kind: t_finetune, inputs: {start: "${finetune}"}}\n', "q.yaml")
    report = Engine(load_pipeline(longer), Registry()).run(force={"expert_a"})
    assert report.ok, report.to_json()
    assert {o.id: o.status for o in report.stages} == {"expert_a": "done", "finetune": "cached", "again": "done"}
    assert Path(Registry().resolve("expert_a@v2").path).is_relative_to(moved)
    assert not store_home.exists()


def test_damaged_artifacts_are_named_with_the_stage_that_rebuilds_them(tmp_path, store_home):
    path = write(tmp_path, CHAIN)
    assert Engine(load_pipeline(path), Registry()).run().ok
    rec = Registry().resolve("expert_a@v1")
    policy = Path(rec.path) / "policy.json"
    policy.write_text(policy.read_text()[:5])  # truncated

    rows = {r.id: r for r in plan(load_pipeline(path), Registry())}
    assert rows["expert_a"].status == "blocked" and rows["finetune"].reason == "needs blocked stage expert_a"
    assert "expert_a@v1 is damaged" in rows["expert_a"].reason and f"{path} --force expert_a" in rows["expert_a"].reason
    report = Engine(load_pipeline(path), Registry()).run()
    assert not report.ok and {o.id: o.status for o in report.stages} == {"expert_a": "failed", "finetune": "blocked"}
    shown = invoke(store_home, "registry", "show", "expert_a@v1")
    assert shown.exit_code == 1 and "expert_a@v1 is damaged" in shown.output
    packed = invoke(store_home, "registry", "pack", "expert_a@v1", str(tmp_path / "packed"))
    assert packed.exit_code != 0 and "damaged" in packed.output and not (tmp_path / "packed").exists()

    # a registry ref to it blocks its consumer; --force rebuilds it and the rest follows
    consumer = write(tmp_path, 'stages:\n  ft: {kind: t_finetune, inputs: {start: "expert_a@v1"}}\n', "c.yaml")
    assert "damaged" in plan(load_pipeline(consumer), Registry())[0].reason
    policy.unlink()  # missing altogether
    assert "policy.json is missing" in Registry().damage(rec)
    assert Engine(load_pipeline(path), Registry()).run(force={"expert_a"}).ok


def test_same_size_edits_are_caught_by_the_hash(tmp_path, store_home):
    path = write(tmp_path, CHAIN)
    assert Engine(load_pipeline(path), Registry()).run().ok
    rec = Registry().resolve("expert_a@v1")
    policy = Path(rec.path) / "policy.json"
    text = policy.read_text()
    policy.write_text(text.replace('"value": 1.0', '"value": 7.0'))  # same size, new mtime: hashed
    assert "do not match its digest" in Registry().damage(rec)


def _checkpoint(directory: Path, weight: float, steps_per_s: float) -> Path:
    import torch

    directory.mkdir(parents=True)
    curves = [{"iteration": i, "loss": 0.5 / (i + 1), "steps_per_s": steps_per_s * (i + 1),
               "collect_steps_per_s": 2 * steps_per_s} for i in range(3)]
    torch.save({"actor_state_dict": {"w": torch.full((4, 3), weight)}, "iter": 3,
                "infos": {"curves": curves, "policy": {"terrains": ["walk"]}}}, directory / "policy.pt")
    with open(directory / "curves.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(curves[0]))
        w.writeheader()
        w.writerows(curves)
    (directory / "config.json").write_text('{"seed": 0}')
    return directory


def test_identity_leaves_out_wall_clock_figures(tmp_path):
    slow = dir_digest(_checkpoint(tmp_path / "slow", 0.25, 100.0))
    fast = dir_digest(_checkpoint(tmp_path / "fast", 0.25, 350.0))
    other = dir_digest(_checkpoint(tmp_path / "other", 0.26, 100.0))
    assert slow == fast and slow != other
    (tmp_path / "fast" / "lineage.json").write_text("[]")  # history is not identity either
    assert dir_digest(tmp_path / "fast") == slow
    (tmp_path / "fast" / "config.json").write_text('{"seed": 1}')
    assert dir_digest(tmp_path / "fast") != slow


def test_pipelines_with_other_prefixes_share_artifacts_under_their_own_names(tmp_path, store_home, capsys):
    from orchestrator.cli.eval_cmds import _pipeline_artifacts

    a = write(tmp_path, "name: a\nname_prefix: a_\n" + CHAIN, "a.yaml")
    b = write(tmp_path, "name: b\nname_prefix: b_\n" + CHAIN + '  evaluate: {kind: t_eval, inputs: {policies: '
              '["${finetune}"]}}\n', "b.yaml")
    assert Engine(load_pipeline(a), Registry()).run().ok
    report = Engine(load_pipeline(b), Registry()).run()
    assert {o.id: (o.status, o.artifact) for o in report.stages} == {
        "expert_a": ("cached", "b_expert_a@v1"), "finetune": ("cached", "b_finetune@v1"),
        "evaluate": ("done", "b_evaluate@v1")}
    reg = Registry()
    shared = reg.resolve("b_finetune@v1")
    assert shared.path == reg.resolve("a_finetune@v1").path and shared.parents == ("b_expert_a@v1",)
    assert shared.pipeline == "b" and shared.metadata["same_as"] == "a_finetune@v1"
    assert statuses(plan(load_pipeline(b), reg)) == {"expert_a": "cached", "finetune": "cached", "evaluate": "cached"}
    assert reg.lineage("b_evaluate@v1")["parents"][0]["parents"][0]["ref"] == "b_expert_a@v1"

    # the report lists each stage under this pipeline's names, and names a stage that has no artifact
    found, _, _ = _pipeline_artifacts(str(b))
    assert [a.name for a in found] == ["b_expert_a", "b_finetune", "b_evaluate"]
    longer = write(tmp_path, b.read_text() + '  more: {kind: t_finetune, inputs: {start: "${finetune}"}}\n', "c.yaml")
    found, _, _ = _pipeline_artifacts(str(longer))
    assert len(found) == 3 and "report: stage more has no artifact (run: not cached)" in capsys.readouterr().err
    # a stage whose config changed since it ran: its newest version is reported, and said not to be current
    changed = write(tmp_path, b.read_text().replace("{value: 1}", "{value: 2}"), "d.yaml")
    found, _, _ = _pipeline_artifacts(str(changed))
    assert [a.ref for a in found] == ["b_expert_a@v1", "b_finetune@v1", "b_evaluate@v1"]
    assert "report: stage expert_a: b_expert_a@v1 is not current (run: " in capsys.readouterr().err


def test_debris_of_crashes_is_cleaned_by_a_rerun_and_by_gc(tmp_path, store_home):
    import json
    import socket
    import subprocess
    import sys

    from mlflow import MlflowClient

    from registry.gc import DRIVER_TAG

    path = write(tmp_path, CHAIN)
    assert Engine(load_pipeline(path), Registry()).run().ok
    reg = Registry()
    expert = reg.resolve("expert_a@v1")
    client = MlflowClient(tracking_uri=reg.tracking_uri)
    exp = client.get_experiment_by_name("p").experiment_id

    # a registered stage's work dir left behind; a later stage's stale RUNNING run from a dead driver
    leftover = store_home / "work" / expert.content_key
    (leftover / "output").mkdir(parents=True)
    longer = write(tmp_path, CHAIN + '  again: {kind: t_finetune, inputs: {start: "${finetune}"}}\n', "q.yaml")
    stale = client.create_run(exp, run_name="again", tags={"parkour.content_key": "not-yet-known"}).info.run_id
    report = Engine(load_pipeline(longer), Registry()).run()
    assert report.ok and not leftover.exists()
    again = Registry().resolve("again@v1")
    dead_same_key = client.create_run(client.get_experiment_by_name("q").experiment_id, run_name="again",
                                      tags={"parkour.content_key": again.content_key})
    Engine(load_pipeline(longer), Registry()).run(force={"again"})
    assert client.get_run(dead_same_key.info.run_id).info.status == "KILLED"  # the rerun closed its dead attempt

    # what gc finds: a dead driver's pipeline run, a model that never became a version, an interrupted write,
    # and an unfinished stage's checkpoint (kept)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    ghost = client.create_run(exp, run_name="p", tags={DRIVER_TAG: f"{socket.gethostname()}:{dead.stdout.strip()}"})
    pending = client.create_logged_model(exp, name="expert_a")
    (tmp_path / "half").mkdir()
    (tmp_path / "half" / "policy.json").write_text("{")
    client.log_model_artifacts(pending.model_id, str(tmp_path / "half"))
    unfinished = store_home / "work" / "0123456789abcdef01234567"
    unfinished.mkdir()
    (unfinished / "checkpoint.pt").write_text("step 3")
    (unfinished / "checkpoint.tmp").write_text("cut sh")

    dry = invoke(store_home, "registry", "gc", "--dry-run", "--json")
    assert dry.exit_code == 0, dry.output
    found = json.loads(dry.output)
    assert any(pending.model_id in r for r in found["removed"])
    assert any(ghost.info.run_id in r for r in found["removed"])
    assert any("checkpoint.tmp" in r for r in found["removed"]) and any("resumable" in k for k in found["kept"])
    assert any(stale in r for r in found["removed"])  # RUNNING, and no driver holds its key
    assert (unfinished / "checkpoint.tmp").exists() and client.get_run(ghost.info.run_id).info.status == "RUNNING"

    done = invoke(store_home, "registry", "gc")
    assert done.exit_code == 0, done.output
    assert client.get_run(ghost.info.run_id).info.status == "KILLED"
    assert client.get_run(stale).info.status == "KILLED"
    assert not (unfinished / "checkpoint.tmp").exists() and (unfinished / "checkpoint.pt").exists()
    assert pending.model_id not in {m.model_id for m in client.search_logged_models([exp])}
    assert all(Registry().damage(r) == "" for r in Registry().list())
    assert statuses(plan(load_pipeline(longer), Registry())) == {"expert_a": "cached", "finetune": "cached",
                                                                  "again": "cached"}
    assert "unfinished stage's work" in invoke(store_home, "registry", "gc", "--work").output
    assert not unfinished.exists()


@pytest.fixture
def small_disk(tmp_path, _mlflow_template):
    """A 4 MB tmpfs holding a store (needs the right to mount: root here, skipped elsewhere)."""
    import subprocess

    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(disk)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        (disk / "home").mkdir()
        shutil.copyfile(_mlflow_template, disk / "home" / "mlflow.db")
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def cli(capsys, *args) -> tuple[int, str, str]:
    """The `parkour` app as its console script calls it (OneLineErrors included): exit code, stdout, stderr."""
    capsys.readouterr()
    try:
        app(list(args))
        code = 0
    except SystemExit as e:
        code = e.code or 0
    out, err = capsys.readouterr()
    return code, out, err


def test_a_full_disk_and_an_unusable_store_are_one_line_each(tmp_path, small_disk, monkeypatch, capsys):
    home = small_disk / "home"
    monkeypatch.setenv("PARKOUR_HOME", str(home))
    path = write(tmp_path, CHAIN)
    filler = small_disk / "filler"
    with filler.open("wb") as f:  # leave 24 kB
        f.write(b"\0" * (shutil.disk_usage(small_disk).free - (24 << 10)))

    code, _, err = cli(capsys, "pipeline", "run", str(path))
    assert code == 1 and "Traceback" not in err, err
    assert err.splitlines()[-1] == (f"error: the disk holding {home} is full (writing MLflow's database); free space "
                                    "and run again: registered artifacts are kept, stages resume from their "
                                    "checkpoints")
    assert Registry().list() == []  # nothing registered as if valid
    filler.unlink()
    assert cli(capsys, "pipeline", "run", str(path))[0] == 0
    assert statuses(plan(load_pipeline(path), Registry())) == {"expert_a": "cached", "finetune": "cached"}

    for bad_home, words in ((path, "is not a directory"), (path / "sub", "p.yaml is not a directory")):
        monkeypatch.setenv("PARKOUR_HOME", str(bad_home))
        for args in (["pipeline", "plan", str(path)], ["pipeline", "run", str(path)], ["registry", "list"]):
            code, _, err = cli(capsys, *args)
            assert code == 1 and err.count("\n") == 1 and words in err, (args, err)
    monkeypatch.setenv("PARKOUR_HOME", str(home))
    (home / "index.db").write_bytes(b"not a database")
    code, _, err = cli(capsys, "pipeline", "plan", str(path))
    assert code == 1 and "index.db is damaged" in err and "rebuild-index" in err and err.count("\n") == 1
    code, out, err = cli(capsys, "registry", "rebuild-index")
    assert code == 0 and "2 version(s)" in out, err
    assert statuses(plan(load_pipeline(path), Registry())) == {"expert_a": "cached", "finetune": "cached"}

    # a read-only store: named before any work (root writes through permissions, not through a read-only mount)
    import subprocess

    ro = small_disk / "ro"
    ro.mkdir()
    for cmd in (["mount", "--bind", str(home), str(ro)], ["mount", "-o", "remount,ro,bind", str(ro)]):
        assert subprocess.run(cmd, capture_output=True).returncode == 0
    try:
        monkeypatch.setenv("PARKOUR_HOME", str(ro))
        code, _, err = cli(capsys, "pipeline", "run", str(path), "--force", "finetune")
        assert code == 1 and err == f"error: $PARKOUR_HOME {ro} is not usable: Read-only file system\n"
    finally:
        subprocess.run(["umount", str(ro)], capture_output=True)


def test_evaluate_refuses_what_is_not_a_usable_policy_in_one_line(tmp_path, store_home, capsys):
    path = write(tmp_path, CHAIN + '  evaluate: {kind: t_eval, inputs: {policies: ["${finetune}"]}}\n')
    assert Engine(load_pipeline(path), Registry()).run().ok
    for ref, words in (("nobody@v1", "no artifact nobody@v1"),
                       ("evaluate@v1", "evaluate@v1 is an artifact of kind evaluation, not a policy")):
        code, _, err = cli(capsys, "evaluate", ref, "--terrain", "walk")
        assert code == 2 and err.count("\n") == 1 and words in err, err
    (Path(Registry().resolve("finetune@v1").path) / "policy.json").unlink()
    code, _, err = cli(capsys, "evaluate", "finetune@v1", "--terrain", "walk")
    assert code == 2 and "finetune@v1 is damaged" in err and err.count("\n") == 1


def test_a_rerun_closes_the_pipeline_run_of_a_driver_that_died(tmp_path, store_home):
    import socket
    import subprocess
    import sys

    from mlflow import MlflowClient

    from registry.gc import DRIVER_TAG

    path = write(tmp_path, CHAIN)
    assert Engine(load_pipeline(path), Registry()).run().ok
    client = MlflowClient(tracking_uri=Registry().tracking_uri)
    exp = client.get_experiment_by_name("p").experiment_id
    pid = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    ghost = client.create_run(exp, run_name="p", tags={DRIVER_TAG: f"{socket.gethostname()}:{pid.stdout.strip()}"})
    assert Engine(load_pipeline(path), Registry()).run(force={"finetune"}).ok
    assert client.get_run(ghost.info.run_id).info.status == "KILLED"
