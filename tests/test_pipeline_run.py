"""Running pipelines: cache by content key, selective rerun, failures that leave the rest intact, a killed worker that
resumes from its checkpoint, and two concurrent runs on one store."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds

from orchestrator.engine import Engine
from orchestrator.loader import load_pipeline
from orchestrator.plan import plan
from orchestrator.status import pipeline_status
from registry import Registry

TESTS = Path(__file__).resolve().parent


@pytest.fixture(autouse=True)
def pinned_code_version(monkeypatch):
    """Subprocess drivers hash the sources again; pin the code version so edits elsewhere during a test run
    cannot change the keys between the test process and its `parkour` subprocesses."""
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")

CHAIN = """\
stages:
  expert_a: {kind: t_expert, config: {value: 1}}
  expert_b: {kind: t_expert, config: {value: 2}, inputs: {init_from: "${expert_a}"}}
  expert_c: {kind: t_expert, config: {value: C}}
  distill: {kind: t_distill, inputs: {experts: ["${expert_a}", "${expert_b}", "${expert_c}"]}}
  finetune: {kind: t_finetune, inputs: {start: "${distill}"}}
"""


def write(tmp_path: Path, text: str, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def statuses(report) -> dict[str, str]:
    return {o.id: o.status for o in report.stages}


def run(path: Path, **kw):
    return Engine(load_pipeline(path), Registry()).run(**kw)


def test_cache_and_selective_rerun(tmp_path, store_home):
    path = write(tmp_path, CHAIN.replace("value: C", "value: 3"))
    first = run(path)
    assert first.ok and set(statuses(first).values()) == {"done"}
    again = run(path)
    assert statuses(again) == dict.fromkeys(statuses(first), "cached")
    assert [o.artifact for o in again.stages] == [o.artifact for o in first.stages]

    path = write(tmp_path, CHAIN.replace("value: C", "value: 4"))  # change one expert
    rows = {r.id: r.status for r in plan(load_pipeline(path), Registry())}
    assert rows == {"expert_a": "cached", "expert_b": "cached", "expert_c": "run", "distill": "run",
                    "finetune": "run"}
    third = run(path)
    assert statuses(third) == {"expert_a": "cached", "expert_b": "cached", "expert_c": "done", "distill": "done",
                               "finetune": "done"}
    reg = Registry()
    assert [r.version for r in reg.list(name="expert_a")] == [1]
    assert reg.resolve("finetune@latest").version == 2
    ft = json.loads((Path(reg.resolve("finetune@latest").path) / "policy.json").read_text())
    assert ft["value"] == 1 + (1 + 1 + 2 + 4) + 1  # finetune + distill(a, b = 2 + a, c) inputs flowed through


def test_force_reruns_a_stage_and_only_descendants_whose_inputs_changed(tmp_path, store_home):
    path = write(tmp_path, """\
        stages:
          expert_a: {kind: t_expert, config: {value: 1}}
          expert_b: {kind: t_expert, config: {value: 2}}
          distill: {kind: t_distill, inputs: {experts: ["${expert_a}", "${expert_b}"]}}
        """)
    run(path)
    forced = run(path, force={"expert_a"})
    # the test stages are deterministic: expert_a's rerun has the same bytes, so nothing downstream is invalidated
    assert statuses(forced) == {"expert_a": "done", "expert_b": "cached", "distill": "cached"}
    reg = Registry()
    assert [r.version for r in reg.list(name="expert_a")] == [1, 2]
    assert reg.find(forced.stages[0].key).version == 2  # the newest version with that key is the one reused
    with pytest.raises(KeyError, match="no stage nope"):
        run(path, force={"nope"})


def test_versions_mlflow_has_but_the_index_lacks_are_adopted_not_retrained(tmp_path, store_home):
    """A crash between MLflow's new version and our index row (or a lost index) costs no training."""
    path = write(tmp_path, """\
        stages:
          expert_a: {kind: t_expert, config: {value: 1}}
          distill: {kind: t_distill, inputs: {experts: ["${expert_a}"]}}
        """)
    first = run(path)
    (store_home / "index.db").unlink()
    again = run(path)
    assert statuses(again) == {"expert_a": "cached", "distill": "cached"}
    assert [o.artifact for o in again.stages] == [o.artifact for o in first.stages]
    assert Registry().resolve("distill@v1").parents == ("expert_a@v1",)


def test_stage_run_standalone_registers_and_caches(tmp_path, store_home):
    from typer.testing import CliRunner

    from orchestrator.cli import app

    cli = CliRunner()
    base = write(tmp_path, "value: 2\n", "base.yaml")
    first = cli.invoke(app, ["stage", "run", "t_expert", "--config", str(base), "--name", "base", "--json"])
    assert first.exit_code == 0, first.output
    assert json.loads(first.stdout)["artifact"] == "base@v1"
    tune = write(tmp_path, "config:\n  value: 3\ninputs: {start: base@latest}\n", "tune.yaml")
    out = cli.invoke(app, ["stage", "run", "t_finetune", "--config", str(tune), "--json"])
    assert out.exit_code == 0, out.output
    rec = Registry().resolve(json.loads(out.stdout)["artifact"])
    assert rec.name == "t_finetune" and rec.parents == ("base@v1",) and rec.metrics["final_reward"] == 5.0
    again = cli.invoke(app, ["stage", "run", "t_finetune", "--config", str(tune), "--json"])
    assert json.loads(again.stdout)["status"] == "cached"
    bad = write(tmp_path, "value: 1\nsteps: lots\n", "bad.yaml")
    err = cli.invoke(app, ["stage", "run", "t_expert", "--config", str(bad)])
    assert err.exit_code == 2 and err.stderr.startswith(f"error: {bad}:2: steps: Input should be a valid integer")


def test_a_stage_that_only_copies_files_leaves_the_threads_to_the_training_stages(tmp_path, store_home):
    """A training stage that becomes ready while an import is still running gets every thread, not what is left."""
    path = write(tmp_path, """\
        executor: {kind: local, threads: 2}
        stages:
          copy_slow: {kind: t_copy, config: {steps: 4, sleep: 0.5}}
          copy_fast: {kind: t_copy, config: {steps: 1}}
          train: {kind: t_expert, inputs: {init_from: "${copy_fast}"}}
        """)
    assert run(path).ok
    reg = Registry()
    train, slow = reg.resolve("train"), reg.resolve("copy_slow")
    assert train.metadata["started"] < slow.metadata["ended"]  # it started while the slow copy ran
    assert train.metadata["num_threads"] == 2 and slow.metadata["num_threads"] == 1


def test_each_artifact_records_the_threads_it_was_built_with(tmp_path, store_home):
    """torch's reductions differ between thread counts: the count a rerun must match is on the record."""
    from typer.testing import CliRunner

    from orchestrator.cli import app

    path = write(tmp_path, """\
        executor: {kind: local, threads: 2}
        stages:
          one: {kind: t_expert, threads: 1, config: {value: 1}}
          two: {kind: t_expert, threads: 2, config: {value: 2}}
        """)
    assert run(path).ok
    reg = Registry()
    assert [reg.resolve(n).metadata["num_threads"] for n in ("one", "two")] == [1, 2]
    shown = CliRunner().invoke(app, ["registry", "show", "two"])
    assert shown.exit_code == 0 and "threads: 2 (a rerun at another count" in shown.output


def test_failed_stage_keeps_the_others_and_is_reported(tmp_path, store_home):
    text = """\
        stages:
          good: {kind: t_expert, config: {value: 1}}
          flaky: {kind: t_expert, config: {steps: 4, fail_at: FAIL}}
          merged: {kind: t_distill, inputs: {experts: ["${good}", "${flaky}"]}}
        """
    path = write(tmp_path, text.replace("FAIL", "2"))
    report = run(path)
    assert not report.ok
    assert statuses(report) == {"good": "done", "flaky": "failed", "merged": "blocked"}
    assert report.stages[1].error == "RuntimeError: planned failure at step 2"
    status = {r["id"]: r for r in pipeline_status(load_pipeline(path), Registry())}
    assert status["good"]["status"] == "done" and status["flaky"]["status"] == "failed"
    assert "planned failure" in status["flaky"]["error"]
    assert json.loads((Path(status["flaky"]["workdir"]) / "checkpoint.pt").read_text()) == {"step": 2}
    assert Registry().list(name="flaky") == []

    # the fix changes the config, hence the key: a fresh start (resuming the same key is the crash case below)
    fixed = run(write(tmp_path, text.replace("FAIL", "null")))
    assert statuses(fixed) == {"good": "cached", "flaky": "done", "merged": "done"}


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from orchestrator.cli import app; sys.argv[0] = 'parkour'; app()",
            *args]


def _env(home: Path) -> dict[str, str]:
    env = dict(os.environ, PARKOUR_HOME=str(home), PARKOUR_PLUGINS="test_pipeline_kinds")
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), env.get("PYTHONPATH", "")])
    env.pop("PARKOUR_TRACKING_URI", None)
    return env


def _state(home: Path, stage: str) -> tuple[Path, dict] | None:
    for f in (home / "work").glob("*/state.json"):
        try:
            state = json.loads(f.read_text())
        except ValueError:
            continue
        if state.get("stage") == stage:
            return f.parent, state
    return None


def test_killed_worker_resumes_from_its_checkpoint(tmp_path, store_home):
    path = write(tmp_path, """\
        stages:
          quick: {kind: t_expert, config: {value: 1}}
          slow: {kind: t_expert, config: {steps: 60, sleep: 0.05, value: 2}}
        """)
    driver = subprocess.Popen(_cli("pipeline", "run", str(path)), env=_env(store_home),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        found = _state(store_home, "slow")
        ckpt = found[0] / "checkpoint.pt" if found else None
        if ckpt and ckpt.exists() and json.loads(ckpt.read_text() or '{"step": 0}')["step"] >= 5:
            break
        time.sleep(0.05)
    else:
        driver.kill()
        pytest.fail(f"slow stage never checkpointed: {driver.communicate()}")
    workdir, state = found
    os.kill(state["pid"], signal.SIGKILL)
    out, err = driver.communicate(timeout=60)
    assert driver.returncode == 1, (out, err)
    assert "failed slow: worker process died (killed by SIGKILL)" in err
    killed_at = json.loads((workdir / "checkpoint.pt").read_text())["step"]
    assert 5 <= killed_at < 60

    import mlflow

    reg = Registry()
    assert [r.name for r in reg.list()] == ["quick"]  # the finished stage is registered, no partial `slow`
    client = mlflow.MlflowClient(tracking_uri=reg.tracking_uri)
    assert client.search_model_versions("name = 'slow'") == []
    assert {r["id"]: r["status"] for r in pipeline_status(load_pipeline(path), reg)} == {"quick": "done",
                                                                                         "slow": "failed"}
    report = run(path)
    assert statuses(report) == {"quick": "cached", "slow": "done"}
    slow = reg.resolve("slow@latest")
    assert slow.metadata["resumed_from"] == killed_at  # continued, did not start over
    steps = [m.step for m in client.get_metric_history(slow.run_id, "reward")]
    assert steps == list(range(60))  # one whole curve: the killed attempt's steps, then the resumed ones


def test_two_concurrent_runs_on_one_store(tmp_path, store_home):
    path = write(tmp_path, """\
        stages:
          a: {kind: t_expert, config: {steps: 4, sleep: 0.1, value: 1}}
          b: {kind: t_expert, config: {steps: 4, sleep: 0.1, value: 2}}
          c: {kind: t_distill, config: {steps: 2, sleep: 0.1}, inputs: {experts: ["${a}", "${b}"]}}
        """)
    procs = [subprocess.Popen(_cli("pipeline", "run", str(path), "--json"), env=_env(store_home),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    reports = [{s["id"]: s["status"] for s in json.loads(o)["stages"]} for o, _ in outs]
    for sid in ("a", "b", "c"):  # each stage built by exactly one of the two runs, reused by the other
        assert sorted(r[sid] for r in reports) == ["cached", "done"], reports

    import mlflow

    reg = Registry()
    assert [(r.name, r.version) for r in reg.list()] == [("a", 1), ("b", 1), ("c", 1)]
    client = mlflow.MlflowClient(tracking_uri=reg.tracking_uri)
    assert sorted((v.name, int(v.version)) for v in client.search_model_versions()) == [("a", 1), ("b", 1), ("c", 1)]
