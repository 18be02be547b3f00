"""Export of experts and students to TorchScript and ONNX reproduces their actions; export.json describes the inputs."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from stages.policy import read_policy
from stages.export import export_policy, layout_obs
from tests.test_stage_evaluate import tiny_expert


@pytest.fixture(scope="module")
def expert_dir(tmp_path_factory):
    return tiny_expert(tmp_path_factory.mktemp("export"))


def _sample(artifact):
    obs = layout_obs(artifact, 5)
    gen = torch.Generator().manual_seed(0)
    for g in artifact.obs_groups:
        obs[g] = torch.randn(obs[g].shape, generator=gen)
    with torch.no_grad():
        actions = artifact.build(obs).model(obs)
    return torch.cat([obs[g] for g in artifact.obs_groups], dim=-1), actions


def test_torchscript_reproduces_actions(expert_dir, tmp_path):
    x, actions = _sample(read_policy(expert_dir))
    path = export_policy(expert_dir, "torchscript", tmp_path / "ts")
    assert path == tmp_path / "ts" / "policy.pt"
    loaded = torch.jit.load(str(path))
    torch.testing.assert_close(loaded(x), actions)
    meta = json.loads((tmp_path / "ts" / "export.json").read_text())
    assert meta["obs_groups"] == ["proprio", "command", "elevation_fine"] and meta["kind"] == "expert"
    assert sum(np.prod(meta["obs_layout"][g]["shape"]) for g in meta["obs_groups"]) == x.shape[1]


def test_onnx_reproduces_actions(expert_dir, tmp_path):
    from onnx.reference import ReferenceEvaluator  # onnxruntime is not installed; onnx's evaluator runs the graph

    x, actions = _sample(read_policy(expert_dir))
    path = export_policy(expert_dir, "onnx", tmp_path / "walk.onnx")
    out = ReferenceEvaluator(str(path)).run(None, {"obs": x.numpy()})[0]
    np.testing.assert_allclose(out, actions.numpy(), rtol=1e-4, atol=1e-5)
    assert json.loads((tmp_path / "walk.export.json").read_text())["format"] == "onnx"


def test_bad_input(expert_dir, tmp_path):
    with pytest.raises(ValueError, match="format"):
        export_policy(expert_dir, "tflite", tmp_path / "x")
    with pytest.raises(FileNotFoundError, match="policy.pt"):
        export_policy(tmp_path, "onnx", tmp_path / "x.onnx")


# --- students: depth CNN -> LSTM -> MLP with explicit recurrent state --------------------------------------------------

STEPS, BATCH, RESET_AT, RESET_ENVS = 10, 4, 5, [1, 3]


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest: as the stages run torch


@pytest.fixture(scope="module")
def foundation(tmp_path_factory):
    """A real foundation artifact: one tiny walk expert, one iteration of the distill stage (~3 s)."""
    from tests.test_stage_distill import distill, make_expert

    root = tmp_path_factory.mktemp("student")
    torch.set_num_threads(1)
    return distill(root / "distill", [make_expert(root, "walk")], iterations=1)


def _student_sequence(artifact):
    """STEPS observations with fresh proprio/command and, as at 15 Hz, only some camera frames renewed each step."""
    gen = torch.Generator().manual_seed(1)
    obs = layout_obs(artifact, BATCH)
    seq = []
    for t in range(STEPS):
        obs = obs.clone()
        obs["proprio"] = torch.randn(obs["proprio"].shape, generator=gen)
        obs["command"] = torch.randn(obs["command"].shape, generator=gen)
        fresh = 0.15 + 1.85 * torch.rand(obs["depth"].shape, generator=gen)
        renew = torch.rand(obs["depth"].shape[:2], generator=gen) < 0.5 if t else torch.ones(obs["depth"].shape[:2])
        obs["depth"] = torch.where(renew.bool()[..., None, None], fresh, obs["depth"])
        seq.append(obs)
    return seq


def _live_actions(artifact, seq):
    """The StudentModel as rsl_rl runs it: internal hidden state, reset of the done envs mid-sequence."""
    model = artifact.build(seq[0]).model
    dones = torch.zeros(BATCH)
    dones[RESET_ENVS] = 1
    out = []
    with torch.no_grad():
        for t, obs in enumerate(seq):
            if t == RESET_AT:
                model.reset(dones)
            out.append(model(obs))
    return out


def _run_exported(step, seq, state_shape):
    """Drive an exported policy: explicit (h, c), zeroed for the done envs at the reset."""
    h, c = torch.zeros(state_shape), torch.zeros(state_shape)
    out = []
    for t, obs in enumerate(seq):
        if t == RESET_AT:
            h[:, RESET_ENVS], c[:, RESET_ENVS] = 0.0, 0.0
        actions, h, c = step(obs["proprio"], obs["command"], obs["depth"], h, c)
        out.append(torch.as_tensor(actions))
        h, c = torch.as_tensor(h).clone(), torch.as_tensor(c).clone()
    return out


def _assert_same(got, want):
    for t, (g, w) in enumerate(zip(got, want)):
        torch.testing.assert_close(g, w, atol=1e-5, rtol=1e-5, msg=lambda m: f"step {t}: {m}")


def test_student_torchscript_matches_the_live_model_with_a_reset(foundation, tmp_path):
    from stages.export import student_policy

    artifact = read_policy(foundation.path)
    seq = _student_sequence(artifact)
    want = _live_actions(artifact, seq)
    path = export_policy(foundation.path, "torchscript", tmp_path / "ts")
    meta = json.loads((tmp_path / "ts" / "export.json").read_text())
    state_shape = [d if d != "batch" else BATCH for d in meta["state"]["h"]]
    assert state_shape[0] == 2 and meta["state"]["c"] == meta["state"]["h"]  # the paper's 2-layer LSTM

    in_memory = torch.jit.script(student_policy(artifact, artifact.build(seq[0]).model))
    loaded = torch.jit.load(str(path))
    _assert_same(_run_exported(in_memory, seq, state_shape), want)
    _assert_same(_run_exported(loaded, seq, state_shape), want)
    assert [s.shape for s in loaded.initial_state(BATCH)] == [torch.Size(state_shape)] * 2
    # the state carries memory: the same observations from a zero state give other actions
    h0, c0 = loaded.initial_state(BATCH)
    last = seq[-1]
    assert not torch.allclose(loaded(last["proprio"], last["command"], last["depth"], h0, c0)[0], want[-1], atol=1e-4)


def test_student_onnx_matches_the_live_model_with_a_reset(foundation, tmp_path):
    from onnx.reference import ReferenceEvaluator

    artifact = read_policy(foundation.path)
    seq = _student_sequence(artifact)
    want = _live_actions(artifact, seq)
    path = export_policy(foundation.path, "onnx", tmp_path / "student.onnx")
    meta = json.loads((tmp_path / "student.export.json").read_text())
    session = ReferenceEvaluator(str(path))
    names = [i["name"] for i in meta["inputs"]]
    assert names == session.input_names == ["proprio", "command", "depth", "h", "c"]

    def step(*inputs):
        return session.run(None, {n: x.numpy() for n, x in zip(names, inputs)})

    state_shape = [d if d != "batch" else BATCH for d in meta["state"]["h"]]
    _assert_same(_run_exported(step, seq, state_shape), want)  # batch 4: the batch axis is dynamic


def test_student_export_json_describes_inputs_state_and_depth_preprocessing(foundation, tmp_path):
    from sim.sensors.noise import DepthNoiseConfig

    export_policy(foundation.path, "torchscript", tmp_path / "ts")
    meta = json.loads((tmp_path / "ts" / "export.json").read_text())
    info = read_policy(foundation.path).info
    assert meta["kind"] == "student" and meta["obs_groups"] == ["proprio", "command", "depth"]
    assert meta["obs_layout"] == info["obs_layout"] and meta["layout_hash"] == info["layout_hash"]
    shapes = {i["name"]: i["shape"] for i in meta["inputs"]}
    for g in ("proprio", "command", "depth"):
        assert shapes[g] == ["batch", *info["obs_layout"][g]["shape"]]
    hidden = info["model_cfg"]["memory_hidden_dim"]
    assert shapes["h"] == shapes["c"] == meta["state"]["h"] == [2, "batch", hidden]
    assert [o["name"] for o in meta["outputs"]] == ["actions", "h_out", "c_out"]
    # what the robot needs to reproduce sim.sensors.noise.process_real, in JSON form
    assert meta["depth_preprocessing"] == json.loads(json.dumps(DepthNoiseConfig().real_params()))

    # a student trained with another blur exports that blur (its stage's env.depth_noise)
    other = tmp_path / "other"
    shutil.copytree(foundation.path, other)
    config = json.loads((other / "config.json").read_text())
    config["stage"]["env"] = {**(config["stage"].get("env") or {}), "depth_noise": {"blur_sigma": 0.5}}
    (other / "config.json").write_text(json.dumps(config))
    export_policy(other, "torchscript", tmp_path / "ts_other")
    assert json.loads((tmp_path / "ts_other" / "export.json").read_text())["depth_preprocessing"]["blur_sigma"] == 0.5

    # a student's camera aim is its sensor: evaluations take it, and refuse students aimed differently
    from stages.policy import trained_env

    config["stage"]["env"]["camera_pitch_deg"] = {"front_lower": 80.0}
    (other / "config.json").write_text(json.dumps(config))
    assert trained_env([other])["camera_pitch_deg"] == {"front_lower": 80.0}
    with pytest.raises(ValueError, match=r"trained with different env.camera_pitch_deg .*evaluate them apart"):
        trained_env([other, foundation.path])


def test_cli_registry_export_of_a_foundation(foundation, store_home, tmp_path):
    from typer.testing import CliRunner

    from orchestrator.cli import app
    from registry import Registry

    from registry.contract import dir_digest

    Registry().register(name="foundation", output=foundation, content_key="k" * 16,
                        digest=dir_digest(foundation.path), parents=[], config={}, stage_kind="distill")
    out = tmp_path / "student.pt"
    res = CliRunner().invoke(app, ["registry", "export", "foundation@v1", "--format", "torchscript", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "foundation@v1" in res.output and out.is_file()
    assert json.loads((tmp_path / "student.export.json").read_text())["kind"] == "student"


def test_student_with_another_memory_block_is_refused_by_name(foundation):
    from rsl_rl.utils import resolve_class

    from stages.export import student_policy

    artifact = read_policy(foundation.path)
    cls, cfg = resolve_class({**artifact.info["model_cfg"], "memory": "gru"})
    gru = cls(layout_obs(artifact), {"actor": artifact.obs_groups}, "actor", 12, **cfg)
    with pytest.raises(ValueError, match="lstm memory block.*GRU"):
        student_policy(artifact, gru)
