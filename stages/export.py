"""Export a policy artifact for deployment: TorchScript or ONNX, plus `export.json` describing its inputs.

The exported expert takes the policy's observation groups concatenated in `export.json`'s `obs_groups` order (each
group laid out as in sim/layout.py) and returns the deterministic joint actions; its observation normalizer is inside
the exported graph. A student (foundation or fine-tuned) takes `(proprio, command, depth, h, c)` and returns
`(actions, h, c)`: its LSTM state is explicit (stages.export_student), zeros at an episode's start. Students also carry
the depth-preprocessing parameters (sim.sensors.noise.DepthNoiseConfig `real_params()`) a robot needs to turn its
camera images into what the student saw in training.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict

from stages.policy import PolicyArtifact, read_policy, stage_env

FORMATS = {"torchscript": ".pt", "onnx": ".onnx"}
ONNX_OPSET = 18


def layout_obs(artifact: PolicyArtifact, batch: int = 1) -> TensorDict:
    """Zero observations with the checkpoint's recorded layout: enough to rebuild the model without an env."""
    shapes = {g: d["shape"] for g, d in artifact.info["obs_layout"].items()}
    return TensorDict({g: torch.zeros(batch, *shapes[g]) for g in artifact.obs_groups}, batch_size=[batch])


def _targets(out: Path, fmt: str) -> tuple[Path, Path]:
    """A directory (or a suffix-less path) gets policy.<ext> + export.json; a file path gets a sidecar JSON."""
    out = Path(out)
    if out.is_dir() or not out.suffix:
        out.mkdir(parents=True, exist_ok=True)
        return out / f"policy{FORMATS[fmt]}", out / "export.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    return out, out.with_name(f"{out.stem}.export.json")


def export_policy(artifact_dir: str | Path, fmt: str, out: str | Path) -> Path:
    """Write the deployable policy (expert or student) and its export.json; return the policy file's path."""
    if fmt not in FORMATS:
        raise ValueError(f"export format must be one of {sorted(FORMATS)}, got {fmt!r}")
    artifact = read_policy(artifact_dir)
    model = artifact.build(layout_obs(artifact), f"export of {artifact_dir}").model
    policy_file, meta_file = _targets(Path(out), fmt)
    if hasattr(model, "low"):  # a skill-combination baseline: the high level and its frozen low level in one graph
        from stages.export_baselines import export_composed

        return export_composed(artifact, model, fmt, policy_file, meta_file)
    if artifact.kind == "student":
        policy = student_policy(artifact, model)
        _write_student(policy, fmt, policy_file)
        meta = {**export_info(artifact, fmt, policy_file), **policy.describe(),
                "input": "proprio, command, depth (cameras, H, W) and the LSTM state h, c",
                "output": "joint position actions (deterministic mean) and the next h, c"}
        meta_file.write_text(json.dumps(meta, indent=2))
        return policy_file
    if fmt == "torchscript":
        torch.jit.script(model.as_jit().cpu().eval()).save(str(policy_file))
    else:
        onnx_model = model.as_onnx().cpu().eval()
        torch.onnx.export(onnx_model, onnx_model.get_dummy_inputs(), str(policy_file), export_params=True,
                          opset_version=ONNX_OPSET, input_names=onnx_model.input_names,
                          output_names=onnx_model.output_names, dynamic_axes={"obs": {0: "batch"}}, dynamo=False)
    meta_file.write_text(json.dumps(export_info(artifact, fmt, policy_file), indent=2))
    return policy_file


def export_info(artifact: PolicyArtifact, fmt: str, policy_file: Path) -> dict[str, Any]:
    info = artifact.info
    meta = {"format": fmt, "file": policy_file.name, "kind": info["kind"], "name": artifact.name,
            "source": str(artifact.path), "obs_groups": list(info["obs_groups"]), "obs_layout": info["obs_layout"],
            "layout_hash": info["layout_hash"], "num_actions": 12, "input": "obs groups concatenated in order",
            "output": "joint position actions (deterministic mean)"}
    if info["kind"] == "student" and "depth" in info["obs_groups"]:
        from sim.config import DepthNoiseConfig

        # the clip and blur the student was trained with (its stage's `env.depth_noise`), for the real images
        noise = DepthNoiseConfig(**stage_env(artifact.path).get("depth_noise", {}))
        meta["depth_preprocessing"] = noise.real_params()
    return meta


def student_policy(artifact: PolicyArtifact, model: torch.nn.Module) -> torch.nn.Module:
    from stages.export_student import IMAGE_INPUT, StudentPolicy

    image = artifact.info["obs_layout"].get(IMAGE_INPUT, {}).get("shape", [])
    return StudentPolicy(model, image, f"export of {artifact.path}").eval()


def _write_student(policy: torch.nn.Module, fmt: str, policy_file: Path) -> None:
    from stages.export_student import INPUT_NAMES, OUTPUT_NAMES, dynamic_axes

    if fmt == "torchscript":
        torch.jit.script(policy).save(str(policy_file))
        return
    with torch.no_grad(), warnings.catch_warnings():
        # The tracer flags nn.LSTM's own input-size checks, and the exporter warns about a fixed-batch state, which
        # is exactly what passing h and c as inputs avoids (the test runs the graph at another batch size).
        warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
        warnings.filterwarnings("ignore", message="Exporting a model to ONNX with a batch_size other than 1")
        torch.onnx.export(policy, policy.dummy_inputs(), str(policy_file), export_params=True,
                          opset_version=ONNX_OPSET, input_names=INPUT_NAMES, output_names=OUTPUT_NAMES,
                          dynamic_axes=dynamic_axes(), dynamo=False)
