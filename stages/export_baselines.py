"""Deployment export of the skill-combination baselines (`stages.skills.compose.ComposedPolicy`).

`ComposedExport.forward(proprio, command, depth, *low_inputs, h, c) -> (actions, high_level, h, c)`: the high level
is the student's export (`stages.export_student.StudentPolicy`: explicit LSTM state, normalizer inside), its output
(skill scores and command residual, or a latent) goes through the frozen low level inside the same graph, the
experts or the VAE's decoder with their normalizers. `low_inputs` are the groups the low level reads beyond the
student's (the experts' elevation map: a hierarchical policy needs it on the robot; the decoder reads none).
"""

from __future__ import annotations

import copy
import json
import warnings
from pathlib import Path

import torch
import torch.nn as nn

from stages.export_student import FLAT_INPUTS, IMAGE_INPUT, StudentPolicy


class ComposedExport(nn.Module):
    def __init__(self, model: nn.Module, image_shape: list[int], source: str) -> None:
        super().__init__()
        self.high = StudentPolicy(model.high, image_shape, source)
        self.low = copy.deepcopy(model.low).cpu().eval()
        own = (*FLAT_INPUTS, IMAGE_INPUT)
        self.low_inputs = [g for g in self.low.obs_groups if g not in own]
        self.low_dims = [int(model.low_layout[g]) for g in self.low_inputs]
        self.input_names = [*own, *self.low_inputs, "h", "c"]
        self.output_names = ["actions", "high_level", "h_out", "c_out"]

    def forward(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, ...]:
        proprio, command, depth = inputs[:3]
        h, c = inputs[-2:]
        high, h_out, c_out = self.high(proprio, command, depth, h, c)
        obs = {"proprio": proprio, "command": command, **dict(zip(self.low_inputs, inputs[3:-2]))}
        return self.low(obs, high), high, h_out, c_out

    def dummy_inputs(self, batch: int = 1) -> tuple[torch.Tensor, ...]:
        p = self.high.dummy_inputs(batch)
        return (*p[:3], *(torch.zeros(batch, d) for d in self.low_dims), *p[3:])

    def dynamic_axes(self) -> dict[str, dict[int, str]]:
        axes = {n: {0: "batch"} for n in self.input_names[:-2] + self.output_names[:2]}
        axes.update({n: {1: "batch"} for n in ("h", "c", "h_out", "c_out")})
        return axes

    def describe(self) -> dict:
        d = self.high.describe()
        inputs = d["inputs"][:3] + [{"name": g, "shape": ["batch", n]} for g, n in zip(self.low_inputs, self.low_dims)]
        return {**d, "inputs": inputs + d["inputs"][3:],
                "outputs": [d["outputs"][0], {"name": "high_level", "shape": ["batch", int(self.low.input_dim)]},
                            *d["outputs"][1:]],
                "input": ", ".join(self.input_names) + " (each group laid out as in sim/layout.py)",
                "output": "joint position actions (the low level's, from the high level's mode), the high level's "
                          "output, the next h, c"}


def export_composed(artifact, model: nn.Module, fmt: str, policy_file: Path, meta_file: Path) -> Path:
    from stages.export import ONNX_OPSET, export_info

    image = artifact.info["obs_layout"].get(IMAGE_INPUT, {}).get("shape", [])
    policy = ComposedExport(model, image, f"export of {artifact.path}").eval()
    with torch.no_grad(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
        warnings.filterwarnings("ignore", message="Exporting a model to ONNX with a batch_size other than 1")
        if fmt == "torchscript":  # traced: the graph has no data-dependent branches (all experts run)
            torch.jit.trace(policy, policy.dummy_inputs(2)).save(str(policy_file))
        else:
            torch.onnx.export(policy, policy.dummy_inputs(), str(policy_file), export_params=True,
                              opset_version=ONNX_OPSET, input_names=policy.input_names,
                              output_names=policy.output_names, dynamic_axes=policy.dynamic_axes(), dynamo=False)
    meta = {**export_info(artifact, fmt, policy_file), **policy.describe()}
    meta_file.write_text(json.dumps(meta, indent=2))
    return policy_file
