"""A student policy (depth CNN -> LSTM -> MLP) as a stateless module for deployment, with explicit recurrent state.

`StudentPolicy.forward(proprio, command, depth, h, c) -> (actions, h, c)`: one 50 Hz control step. `h` and `c` are the
LSTM's hidden and cell states, `(num_layers, batch, hidden)`; a new episode starts from zeros (`initial_state`). The
flat groups' observation normalizer is inside; the actions are the deterministic mean. Unlike the training model it
keeps no frame cache: the CNN runs on every frame it is given (the cache is an exact shortcut, so the actions agree).
"""

from __future__ import annotations

import copy
from typing import Any

import torch
import torch.nn as nn

FLAT_INPUTS = ("proprio", "command")
IMAGE_INPUT = "depth"
INPUT_NAMES = [*FLAT_INPUTS, IMAGE_INPUT, "h", "c"]
OUTPUT_NAMES = ["actions", "h_out", "c_out"]


class StudentPolicy(nn.Module):
    """TorchScript- and ONNX-friendly copy of a `stages.models.StudentModel` with an LSTM memory."""

    def __init__(self, model: nn.Module, image_shape: tuple[int, int, int] | list[int],
                 source: str = "student") -> None:
        super().__init__()
        rnn = getattr(model.memory, "rnn", None)
        if not isinstance(rnn, nn.LSTM):
            raise ValueError(f"{source}: export supports the lstm memory block; this student's memory is "
                             f"{type(rnn or model.memory).__name__}")
        if list(model.obs_groups) != list(FLAT_INPUTS) or model.image_group != IMAGE_INPUT:
            raise ValueError(f"{source}: export expects a student reading {[*FLAT_INPUTS, IMAGE_INPUT]}; this one "
                             f"reads {[*model.obs_groups, model.image_group]}")
        dims = [int(d) for d in model._dims_1d]
        starts = [sum(dims[:i]) for i in range(len(dims))]
        span = {g: list(range(s, s + d)) for g, s, d in zip(model.obs_groups, starts, dims)}
        # columns of the normalized flat observations that also feed the memory, in memory_obs order
        self.register_buffer("memory_columns", torch.tensor([i for g in model.memory_obs for i in span[g]]))
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer).cpu()
        self.encoder = copy.deepcopy(model.encoder).cpu()
        self.rnn = copy.deepcopy(rnn).cpu()
        self.mlp = copy.deepcopy(model.mlp).cpu()
        dist = model.distribution
        self.deterministic_output = dist.as_deterministic_output_module() if dist is not None else nn.Identity()
        self.flat_dims = dims
        self.image_shape = [int(x) for x in image_shape]  # cameras, H, W
        self.feature_dim = self.image_shape[0] * int(model.encoder.output_dim)
        self.num_layers = int(rnn.num_layers)
        self.hidden_size = int(rnn.hidden_size)

    def forward(self, proprio: torch.Tensor, command: torch.Tensor, depth: torch.Tensor, h: torch.Tensor,
                c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        flat = self.obs_normalizer(torch.cat([proprio, command], dim=-1))
        # constant sizes (not depth.shape[0]) keep the traced ONNX graph free of shape arithmetic
        frames = depth.reshape(-1, self.image_shape[1], self.image_shape[2])
        features = self.encoder(frames).reshape(-1, self.feature_dim)
        memory_in = torch.cat([features, torch.index_select(flat, 1, self.memory_columns)], dim=-1)
        out, (h_out, c_out) = self.rnn(memory_in.unsqueeze(0), (h, c))
        actions = self.deterministic_output(self.mlp(torch.cat([out.squeeze(0), flat], dim=-1)))
        return actions, h_out, c_out

    @torch.jit.export
    def initial_state(self, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Zero `(h, c)` for `batch` robots: the state at the start of every episode."""
        zeros = torch.zeros(self.num_layers, batch, self.hidden_size)
        return zeros, zeros.clone()

    def dummy_inputs(self, batch: int = 1) -> tuple[torch.Tensor, ...]:
        h, c = self.initial_state(batch)
        return (*(torch.zeros(batch, d) for d in self.flat_dims), torch.zeros(batch, *self.image_shape), h, c)

    def describe(self) -> dict[str, Any]:
        """Inputs, outputs and state shapes for export.json ("batch" marks the free batch axis)."""
        state = ["num_layers", "batch", "hidden"]
        state_shape = [self.num_layers, "batch", self.hidden_size]
        return {
            "inputs": [{"name": g, "shape": ["batch", d]} for g, d in zip(FLAT_INPUTS, self.flat_dims)]
            + [{"name": IMAGE_INPUT, "shape": ["batch", *self.image_shape]},
               {"name": "h", "shape": state_shape}, {"name": "c", "shape": state_shape}],
            "outputs": [{"name": OUTPUT_NAMES[0], "shape": ["batch", 12]},
                        {"name": OUTPUT_NAMES[1], "shape": state_shape},
                        {"name": OUTPUT_NAMES[2], "shape": state_shape}],
            "state": {"h": state_shape, "c": state_shape, "axes": state, "memory": "lstm",
                      "reset": "zeros for a new episode (per robot: zero that robot's column of h and c)"},
        }


def dynamic_axes() -> dict[str, dict[int, str]]:
    axes = {n: {0: "batch"} for n in (*FLAT_INPUTS, IMAGE_INPUT, OUTPUT_NAMES[0])}
    axes.update({n: {1: "batch"} for n in ("h", "c", *OUTPUT_NAMES[1:])})
    return axes
