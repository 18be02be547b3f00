"""Replicates on a two-node Ray cluster started on this machine (a head and a worker of one CPU each, as
`ray start --head` and `ray start --address` would make them): the two seeds are submitted together and land one
on each node, and the driver registers every seed once."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest
import seed_kinds  # noqa: F401 — registers t_seeded, t_rollouts

from orchestrator.engine import Engine
from orchestrator.loader import load_pipeline
from registry import Registry

ray = pytest.importorskip("ray")
cluster_utils = pytest.importorskip("ray.cluster_utils")
TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def two_nodes():
    if ray.is_initialized():  # another module's local cluster
        ray.shutdown()
    cluster = cluster_utils.Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    path = os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])
    ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False, configure_logging=False,
             runtime_env={"env_vars": {"PYTHONPATH": path, "PARKOUR_CODE_VERSION": "seed-tests"}})
    yield cluster
    ray.shutdown()
    cluster.shutdown()


# in `make test`: 41-56 s on the 2-core machine (two raylets starting are most of it), ~2 min when it is overloaded
def test_replicates_land_on_both_nodes_and_register_once(two_nodes, tmp_path, store_home, monkeypatch):
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "seed-tests")
    assert len([n for n in ray.nodes() if n["Alive"]]) == 2
    path = tmp_path / "p.yaml"
    path.write_text(textwrap.dedent("""\
        name_prefix: ray_
        executor: ray
        stages:
          expert: {kind: t_seeded, replicates: 2, threads: 1, config: {sleep: 2.0}}
          evaluate: {kind: t_rollouts, threads: 1, inputs: {policies: ["${expert[*]}"]}}
        """))
    report = Engine(load_pipeline(path), Registry()).run()
    assert report.ok, report.to_json()
    reg = Registry()
    seeds = [reg.resolve(f"ray_expert-s{k}") for k in range(2)]
    assert {s.metadata["node"] for s in seeds} == {n["NodeID"] for n in ray.nodes() if n["Alive"]}
    group = [r for r in reg.list() if r.metadata.get("group") == "ray_expert"]
    assert sorted((r.name, r.version) for r in group) == [("ray_expert-s0", 1), ("ray_expert-s1", 1)]
    assert reg.resolve("ray_evaluate").parents == ("ray_expert-s0@v1", "ray_expert-s1@v1")
    again = Engine(load_pipeline(path), Registry()).run()
    assert {o.status for o in again.stages} == {"cached"}
