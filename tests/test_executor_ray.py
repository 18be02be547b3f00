"""The Ray executor on a local 2-CPU cluster: independent stages run at the same time, the driver registers them."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest
import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds

from orchestrator.engine import Engine
from orchestrator.loader import load_pipeline
from registry import Registry

ray = pytest.importorskip("ray")
TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def ray_cluster():
    """One local cluster for the module: starting Ray costs seconds."""
    path = os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False,
             runtime_env={"env_vars": {"PYTHONPATH": path, "PARKOUR_CODE_VERSION": "orchestrator-tests"}})
    yield
    ray.shutdown()


def test_ray_runs_independent_stages_concurrently(ray_cluster, tmp_path, store_home, monkeypatch):
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")
    path = tmp_path / "p.yaml"
    path.write_text(textwrap.dedent("""\
        executor: ray
        stages:
          a: {kind: t_expert, config: {steps: 16, sleep: 0.25, value: 1}}
          b: {kind: t_expert, config: {steps: 16, sleep: 0.25, value: 2}}
          c: {kind: t_distill, inputs: {experts: ["${a}", "${b}"]}}
        """))
    report = Engine(load_pipeline(path), Registry()).run()
    assert report.ok, report.to_json()
    assert {o.id: o.status for o in report.stages} == {"a": "done", "b": "done", "c": "done"}
    reg = Registry()
    a, b, c = (reg.resolve(f"{n}@latest") for n in "abc")
    assert a.metadata["pid"] != b.metadata["pid"] and a.metadata["pid"] != os.getpid()
    # overlapping time windows: both ran at once on the two CPUs
    assert a.metadata["started"] < b.metadata["ended"] and b.metadata["started"] < a.metadata["ended"]
    assert c.metadata["started"] >= max(a.metadata["ended"], b.metadata["ended"])
    assert c.parents == ("a@v1", "b@v1")
    again = Engine(load_pipeline(path), Registry()).run()
    assert {o.status for o in again.stages} == {"cached"}
