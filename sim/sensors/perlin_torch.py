"""The hole step's Perlin field (`sim.sensors.perlin`) in torch, on the device the images are rendered on.

Same lattice, weights and normalisation as the numpy field; (F, H, W) float32 samples. A reset's lattices and phases
are inputs (the env draws them at reset from its numpy generator, so a seed gives the same holes on every device);
only the slices drawn as time crosses an integer come from a `torch.Generator` on the device, so a frame never
waits for the host. Time is advanced in at most `ceil(dt)` fixed passes instead of a data-dependent loop, which
would read a flag back every frame.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from sim.sensors.perlin import axis_weights


def _fade(t: torch.Tensor) -> torch.Tensor:
    return t * t * t * (t * (t * 6 - 15) + 10)


def device_unit_vectors(shape: tuple[int, ...], generator: torch.Generator) -> torch.Tensor:
    v = torch.randn((*shape, 3), generator=generator, device=generator.device, dtype=torch.float64)
    return (v / v.norm(dim=-1, keepdim=True).clamp(min=1e-12)).to(torch.float32)


class TorchPerlinField:
    """`num_fields` noise images of `height` x `width` pixels on `generator`'s device; cells `cell_px` wide."""

    def __init__(self, num_fields: int, height: int, width: int, cell_px: float, generator: torch.Generator) -> None:
        if cell_px <= 0:
            raise ValueError(f"TorchPerlinField: cell_px must be > 0, got {cell_px}")
        self.num_fields, self.height, self.width = int(num_fields), int(height), int(width)
        self.generator, dev = generator, generator.device
        wy, wyo = axis_weights(self.height, cell_px)
        wx, wxo = axis_weights(self.width, cell_px)
        self.lattice = (wy.shape[1], wx.shape[1])
        f32 = lambda a: torch.as_tensor(np.asarray(a, dtype=np.float32), device=dev)  # noqa: E731
        self._left = f32(np.concatenate([wy, wyo], axis=1))
        self._right = f32(np.stack([wxo.T, wx.T]))
        sy, syo, sx, sxo = ((a ** 2).sum(1) for a in (wy, wyo, wx, wxo))
        self._var_xy = f32((np.outer(sy, sxo) + np.outer(syo, sx)).ravel())
        self._var_t = f32(np.outer(sy, sx).ravel())
        k = self.lattice[0] * self.lattice[1]
        self.grad = torch.zeros((self.num_fields, 2, k, 3), dtype=torch.float32, device=dev)
        self.t = torch.zeros(self.num_fields, dtype=torch.float64, device=dev)

    @property
    def lattice_size(self) -> int:
        return self.grad.shape[2]

    def reset(self, ids: torch.Tensor, grad: torch.Tensor, t: torch.Tensor) -> None:
        """These fields' new lattices (len(ids), 2, K, 3) and time phases (len(ids),), drawn by the caller."""
        self.grad[ids] = grad.to(self.grad)
        self.t[ids] = t.to(self.t)

    def advance(self, ids: torch.Tensor, dt: float) -> None:
        """Move these fields `dt` lattice units forward, drawing a new slice where time crosses an integer."""
        t = self.t[ids] + dt
        grad = self.grad[ids]
        for _ in range(max(1, math.ceil(dt))):
            cross = t >= 1.0
            fresh = device_unit_vectors((len(ids), self.lattice_size), self.generator)
            shifted = torch.stack([grad[:, 1], fresh], 1)
            grad = torch.where(cross[:, None, None, None], shifted, grad)
            t = torch.where(cross, t - 1.0, t)
        self.grad[ids], self.t[ids] = grad, t

    def sample(self, ids: torch.Tensor) -> torch.Tensor:
        """Unit-variance noise of these fields at their current time -> (len(ids), height, width) float32."""
        f, (ly, lx), h, w = len(ids), self.lattice, self.height, self.width
        t = self.t[ids]
        wt1 = _fade(t)
        wt = torch.stack([1 - wt1, wt1], 1)
        scale = wt[:, :, None].repeat(1, 1, 3)
        scale[:, :, 2] *= torch.stack([t, t - 1], 1)
        g = torch.einsum("fsc,fskc->cfk", scale.to(torch.float32), self.grad[ids]).reshape(3, f, ly, lx)
        x_part = g[0] @ self._right[0]
        yt_part = g[1:] @ self._right[1]
        out = self._left @ torch.cat([x_part + yt_part[1], yt_part[0]], dim=1)
        var_a = ((wt ** 2).sum(1) / 3.0).to(torch.float32)
        var_b = ((wt[:, 0] ** 2 * t ** 2 + wt[:, 1] ** 2 * (t - 1) ** 2) / 3.0).to(torch.float32)
        std = (var_a[:, None] * self._var_xy + var_b[:, None] * self._var_t).clamp(min=1e-12).sqrt()
        return (out.reshape(f, h * w) / std).reshape(f, h, w)
