"""Swappable memory blocks for the student (the paper uses a 2-layer LSTM; its future work proposes attention).

A memory block is an `nn.Module` with `output_dim` and rsl_rl's recurrent protocol:

- `forward(x, masks=None, hidden_state=None)`: step mode (`masks is None`) takes `(N, D)`, advances its own
  `hidden_state` and returns `(N, output_dim)`; batch mode takes padded trajectories `(T, B, D)` with `masks (T, B)` and
  the stored `hidden_state` at each trajectory's start, and returns the *unpadded* `(T, N, output_dim)`.
- `hidden_state`: a tensor or tuple of tensors shaped `(L, N, H)` (rsl_rl's rollout storage keeps them per step).
- `reset(dones=None, hidden_state=None)` and `detach_hidden_state(dones=None)` as in `rsl_rl.modules.RNN`.

An attention block over the last K steps fits the same protocol with its context window as the `L` axis.
"""

from __future__ import annotations

from functools import partial
from typing import Callable

import torch
import torch.nn as nn

from rsl_rl.modules import RNN

MemoryFactory = Callable[[int, int, int], nn.Module]  # (input_dim, hidden_dim, num_layers) -> block


class RNNMemory(RNN):
    """rsl_rl's LSTM/GRU wrapper, returning `(N, H)` in step mode."""

    def __init__(self, input_dim: int, hidden_dim: int, num_layers: int, rnn_type: str = "lstm"):
        super().__init__(input_dim, hidden_dim, num_layers, rnn_type)
        self.output_dim = hidden_dim

    def forward(self, x: torch.Tensor, masks: torch.Tensor | None = None, hidden_state=None) -> torch.Tensor:
        out = super().forward(x, masks, hidden_state)
        return out if masks is not None else out.squeeze(0)


MEMORY_BLOCKS: dict[str, MemoryFactory] = {
    "lstm": partial(RNNMemory, rnn_type="lstm"),
    "gru": partial(RNNMemory, rnn_type="gru"),
}


def register_memory(name: str, factory: MemoryFactory) -> None:
    MEMORY_BLOCKS[name] = factory


def make_memory(name: str, input_dim: int, hidden_dim: int, num_layers: int) -> nn.Module:
    if name not in MEMORY_BLOCKS:
        raise KeyError(f"student: unknown memory block {name!r}; known: {sorted(MEMORY_BLOCKS)}")
    block = MEMORY_BLOCKS[name](input_dim, hidden_dim, num_layers)
    if not hasattr(block, "output_dim"):
        raise TypeError(f"student: memory block {name!r} has no output_dim")
    return block
