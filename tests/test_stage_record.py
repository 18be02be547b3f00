"""The record stage and behaviour cloning on its dataset: the real env, tiny experts and a tiny depth student."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestrator.context import WorkerContext
from sim.layout import PROPRIO
from stages.base import InputArtifact
from stages.distill.config import DistillConfig
from stages.distill.stage import POLICY_FILE, DistillStage
from stages.models_io import load_checkpoint
from stages.record.config import RecordConfig
from stages.dataset import HEADER_FILE, DatasetWriter, group_spec, load_dataset
from stages.record.stage import RecordStage
from test_stage_distill import SMOKE_ENV, TINY_STUDENT, constant_expert, make_expert

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest: as the stages run torch
LABEL = {"walk": 0.5, "climb": -0.5}  # each constant expert's action on every joint


def record(root: Path, experts: list[InputArtifact], **overrides) -> InputArtifact:
    cfg = RecordConfig(**{"num_envs": 4, "sequence_length": 8, "sequences_per_env": 3, "shard_sequences": 5,
                          "env": SMOKE_ENV, **overrides})
    out = RecordStage(cfg).run(WorkerContext(root, {"experts": experts}, 1))
    assert out.kind == "dataset" and out.metadata["parents"] == [e.ref for e in experts]
    return InputArtifact("rec", 1, "dataset", out.path, out.terrains)


def distill(root: Path, experts, dataset: InputArtifact, **overrides):
    cfg = {"num_envs": 4, "iterations": 1, "env": SMOKE_ENV, "student": TINY_STUDENT, "bc_epochs": 8,
           "bc_batch_sequences": 4, "distill": {"num_steps_per_env": 8, "gradient_length": 4, "learning_rate": 3e-3},
           **overrides}
    return DistillStage(DistillConfig(**cfg)).run(WorkerContext(root, {"experts": experts, "dataset": dataset}, 1))


@pytest.fixture(scope="module")
def experts(tmp_path_factory) -> list[InputArtifact]:
    root = tmp_path_factory.mktemp("experts")
    return [constant_expert(make_expert(root, t), root, v) for t, v in LABEL.items()]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, experts) -> InputArtifact:
    return record(tmp_path_factory.mktemp("record"), experts)


def test_a_recording_reads_back_as_labelled_consecutive_steps(dataset):
    ds = load_dataset(dataset.path, "test")
    assert [s["sequences"] for s in ds.header["shards"]] == [8, 4]  # whole chunks of 4 envs, >= 5 a shard
    assert ds.arrays["obs.depth"].dtype == np.uint8 and ds.arrays["obs.depth"].shape == (12, 8, 4, 32, 48)
    assert ds.arrays["obs.proprio"].shape == (12, 8, PROPRIO.size) and ds.arrays["actions"].shape == (12, 8, 12)
    depth = ds.observations("depth")
    assert 0.0 <= depth.min() and depth.max() <= 2.0 and depth.std() > 0.05  # metres, real images
    # every label is the expert of the step's terrain
    names = ds.header["terrains"]
    expected = np.vectorize(lambda i: LABEL[names[i]])(ds.arrays["terrain_id"])
    assert np.array_equal(ds.arrays["actions"], np.broadcast_to(expected[..., None], (12, 8, 12)).astype(np.float32))
    # the env acted with label + noise (sigma 0.2): the next step's last action, where the episode went on
    last = ds.arrays["obs.proprio"][..., PROPRIO.slice("last_action")]
    going = ds.arrays["dones"][:, :-1] == 0
    residual = (last[:, 1:] - ds.arrays["actions"][:, :-1])[going]
    assert 0.15 < residual.std() < 0.25 and abs(residual.mean()) < 0.03
    # an env's next sequence continues where its last one ended (sequences are chunk-major: index = chunk x envs + env)
    across = (last[4:, 0] - ds.arrays["actions"][:-4, -1])[ds.arrays["dones"][:-4, -1] == 0]
    assert 0.1 < across.std() < 0.3 and np.abs(across).max() < 1.0  # a fresh start would read a last action of 0


def test_the_writer_round_trips_its_arrays(tmp_path):
    rng = np.random.default_rng(0)
    groups = {g: group_spec(g, shape, "uint8", 2.0) for g, shape in (("proprio", (3,)), ("depth", (1, 2, 3)))}
    arrays = {"obs.proprio": rng.normal(size=(3, 4, 3)).astype(np.float32),
              "obs.depth": rng.uniform(0, 2, size=(3, 4, 1, 2, 3)).astype(np.float32),
              "actions": rng.normal(size=(3, 4, 12)).astype(np.float32),
              "dones": rng.integers(0, 2, size=(3, 4)), "terrain_id": rng.integers(0, 9, size=(3, 4))}
    w = DatasetWriter(tmp_path, groups, 4, 2, {"observation": {}})
    w.add({k: v[:1] for k, v in arrays.items()})
    w.add({k: v[1:] for k, v in arrays.items()})  # 1 < 2 sequences: one shard of both calls' 3
    assert w.close()["shards"][0]["sequences"] == 3
    ds = load_dataset(tmp_path, "test")
    for k in ("obs.proprio", "actions", "dones", "terrain_id"):
        assert np.array_equal(ds.arrays[k], arrays[k]), k
    assert np.abs(ds.observations("depth") - arrays["obs.depth"]).max() <= 2.0 / 255 / 2 + 1e-6  # half a count


def test_a_damaged_or_missing_shard_is_refused_by_name(tmp_path, dataset):
    copy = shutil.copytree(dataset.path, tmp_path / "rec")
    shard = copy / "shard_00001.npz"
    data = bytearray(shard.read_bytes())
    data[-100] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"shard_00001.npz is damaged: its sha256 differs from shards\[1\]"):
        load_dataset(copy, "test")
    shard.unlink()
    with pytest.raises(ValueError, match=r"shard_00001.npz is missing \(shards\[1\]"):
        load_dataset(copy, "test")


class Crash(Exception):
    pass


class CrashingContext(WorkerContext):
    """The real worker context, whose process dies after `after` progress reports (a killed recording)."""

    def __init__(self, *args, after: int):
        super().__init__(*args)
        self.after = after

    def progress(self, step: int, total: int, **fields: float) -> None:
        super().progress(step, total, **fields)
        if step >= self.after:
            raise Crash


def test_a_crashed_recording_goes_on_after_its_last_complete_shard(tmp_path, experts):
    cfg = RecordConfig(num_envs=4, sequence_length=4, sequences_per_env=3, shard_sequences=4, env=SMOKE_ENV)
    with pytest.raises(Crash):
        RecordStage(cfg).run(CrashingContext(tmp_path, {"experts": experts}, 1, after=2))
    out = RecordStage(cfg).run(WorkerContext(tmp_path, {"experts": experts}, 1))
    assert out.metadata["resumed_at_chunk"] == 2 and out.metrics["sequences"] == 12
    ds = load_dataset(out.path, "test")
    assert [s["sequences"] for s in ds.header["shards"]] == [4, 4, 4] and ds.num_sequences == 12
    assert sorted(p.name for p in out.path.iterdir()) == [HEADER_FILE, *(f"shard_0000{i}.npz" for i in range(3))]


def test_behaviour_cloning_lowers_the_imitation_loss_then_dagger_goes_on(tmp_path, experts, dataset):
    out = distill(tmp_path, experts, dataset)
    assert out.metadata["parents"] == [e.ref for e in experts] + ["rec@v1"]
    curves = load_checkpoint(out.path / POLICY_FILE)["infos"]["curves"]
    bc = [r for r in curves if r["phase"] == "bc"]
    assert [r["iteration"] for r in bc] == list(range(8)) and curves[-1]["phase"] == "distill"
    print(f"imitation loss on the dataset {bc[0]['bc_loss_start']:.4f} -> {bc[-1]['bc_loss_end']:.4f}")
    assert bc[-1]["bc_loss_end"] <= 0.25 * bc[0]["bc_loss_start"]
    assert {"bc_loss_end_walk", "bc_loss_end_climb"} <= set(bc[-1])
    assert out.metrics["bc_imitation_loss"] == pytest.approx(bc[-1]["bc_loss_end"])
    assert bc[0]["updates_per_s"] > 0 and "steps_per_s" in bc[0]
    # a rerun in the same workdir resumes DAgger; the behaviour cloning is not repeated
    again = load_checkpoint(distill(tmp_path, experts, dataset, iterations=2).path / POLICY_FILE)["infos"]["curves"]
    assert again[:len(curves)] == curves and [r["phase"] for r in again[len(curves):]] == ["distill"]


def _tampered(tmp_path: Path, dataset: InputArtifact, **observation) -> InputArtifact:
    copy = shutil.copytree(dataset.path, tmp_path / "tampered")
    header = json.loads((copy / HEADER_FILE).read_text())
    header["observation"].update(observation)
    (copy / HEADER_FILE).write_text(json.dumps(header))
    return InputArtifact("old_rec", 2, "dataset", copy, dataset.terrains)


def test_a_dataset_recorded_with_other_observation_settings_is_refused_naming_the_field(tmp_path, experts, dataset):
    with pytest.raises(ValueError, match=r"distill: inputs.dataset rec@v1 was recorded with camera_pitch_deg."
                                         r"front_lower 60.0, the student reads 75.0 \(field env.camera_pitch_deg."
                                         r"front_lower\)"):
        distill(tmp_path / "a", experts, dataset, env={**SMOKE_ENV, "camera_pitch_deg": {"front_lower": 75}})
    with pytest.raises(ValueError, match=r"recorded with depth_noise.max_depth 2.0, the student reads 3.0 "
                                         r"\(field env.depth_noise.max_depth\)"):
        distill(tmp_path / "b", experts, dataset, env={**SMOKE_ENV, "depth_noise": {"max_depth": 3.0}})
    with pytest.raises(ValueError, match=r"inputs.dataset old_rec@v2 was recorded with depth image 64x48 "
                                         r"\(4 cameras\), the student reads 48x32 \(4 cameras\) "
                                         r"\(field sim.layout.DEPTH_SHAPE\)"):
        distill(tmp_path / "c", experts, _tampered(tmp_path, dataset, depth_image=[4, 48, 64]))
    with pytest.raises(ValueError, match=r"rec@v1 holds no group 'elevation_fine', which the student reads"):
        distill(tmp_path / "d", experts, dataset, student={**TINY_STUDENT, "reconstruct": "elevation_fine"})
    with pytest.raises(ValueError, match=r"sequences of 8 steps; distill.gradient_length 3 must divide it"):
        distill(tmp_path / "e", experts, dataset, distill={"num_steps_per_env": 3, "gradient_length": 3})


def test_config_refuses_bad_input():
    with pytest.raises(ValueError, match=r"depth_dtype uint8 .* needs env.depth_noise.clip true"):
        RecordConfig(env={"depth_noise": {"clip": False}})
    with pytest.raises(ValueError, match=r"obs_groups: \['lidar'\] given"):
        RecordConfig(obs_groups=("proprio", "lidar"))
    assert RecordConfig(env={"depth_noise": {"clip": False}}, depth_dtype="float16").depth_dtype == "float16"


PIPELINE = """\
stages:
  expert_walk:
    kind: expert
    config: {terrains: {walk: 1.0}, num_envs: 4, iterations: 1, eval_episodes: 0, env: {num_rows: 1},
             ppo: {num_steps_per_env: 4, actor_hidden_dims: [16], critic_hidden_dims: [16]}}
  record:
    kind: record
    config: {num_envs: 4, sequence_length: 4, sequences_per_env: 1, env: {num_rows: 1}}
    inputs: {experts: ["${expert_walk}"]}
  distill:
    kind: distill
    config: {num_envs: 4, iterations: 1, bc_epochs: 1, env: {num_rows: 1}, distill: {num_steps_per_env: 4,
             gradient_length: 4}, student: {cnn_channels: [4, 8, 8], cnn_fc_dims: [32, 16], memory_hidden_dim: 16,
             hidden_dims: [16]}}
    inputs: {experts: ["${expert_walk}"], dataset: "${record}"}
"""


def test_a_pipelines_dataset_has_its_experts_as_lineage_and_the_registry_refuses_it_damaged(tmp_path, store_home):
    from typer.testing import CliRunner

    from orchestrator.cli import app
    from orchestrator.engine import Engine
    from orchestrator.errors import PipelineError
    from orchestrator.loader import load_pipeline, parse_pipeline
    from registry import Registry

    with pytest.raises(PipelineError, match=r"input 'dataset' of a distill stage takes dataset artifacts"):
        parse_pipeline(PIPELINE.replace('dataset: "${record}"', 'dataset: "${expert_walk}"'), "p.yaml")
    path = tmp_path / "p.yaml"
    path.write_text(PIPELINE)
    assert Engine(load_pipeline(path), Registry()).run().ok
    reg = Registry()
    tree = reg.lineage("distill")  # distill <- expert_walk, record <- expert_walk
    assert [p["name"] for p in tree["parents"]] == ["expert_walk", "record"]
    assert tree["parents"][1]["kind"] == "dataset" and [p["name"] for p in tree["parents"][1]["parents"]] == [
        "expert_walk"]
    assert [r for r in reg.resolve("distill").metrics if r.startswith("bc_")] == ["bc_imitation_loss"]
    rec = reg.resolve("record")
    assert reg.damage(rec) == "" and load_dataset(Path(rec.path), "test").num_sequences == 4
    shown = CliRunner().invoke(app, ["registry", "show", "record"], env={"PARKOUR_HOME": str(store_home)})
    assert shown.exit_code == 0 and "record@v1  dataset" in shown.output and "expert_walk@v1" in shown.output
    shard = Path(rec.path) / "shard_00000.npz"
    data = bytearray(shard.read_bytes())
    data[-50] ^= 0xFF
    shard.write_bytes(bytes(data))
    assert "is damaged" in reg.damage(rec, full=True) and "--force record" in reg.damage(rec, full=True)
