"""Export of an expert to TorchScript and ONNX reproduces its actions; export.json describes the inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from stages.evaluate.policy import read_policy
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
