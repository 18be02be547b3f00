"""Slowly evolving Perlin noise for the depth-hole step: 3-D gradient noise over (image row, image column, time).

Every field (one per env and camera) has its own random gradient lattice. Time is the third lattice axis; only the
two time slices that bracket the current time are stored, and a fresh slice is drawn when time crosses an integer,
so the noise evolves forever yet is continuous in time (consecutive frames have nearly the same holes).

All fields sample the same pixel grid, so the interpolation weights of the x-y lattice are one fixed linear map
`basis` (lattice values -> pixels); sampling F fields is a (F, 3K) @ (3K, P) matmul instead of per-pixel gathers.
The noise is divided by its exact per-pixel standard deviation (gradients are random unit vectors, E[g g^T] = I/3),
so thresholds are in sigmas and holes are equally likely everywhere in the image, including on lattice points.
"""

from __future__ import annotations

import numpy as np


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6 - 15) + 10)


def _unit_vectors(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    v = rng.standard_normal((*shape, 3))
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


class PerlinField:
    """`num_fields` independent noise images of `height` x `width` pixels; lattice cells are `cell_px` pixels wide."""

    def __init__(self, num_fields: int, height: int, width: int, cell_px: float, rng: np.random.Generator) -> None:
        if cell_px <= 0:
            raise ValueError(f"PerlinField: cell_px must be > 0, got {cell_px}")
        self.num_fields, self.height, self.width = int(num_fields), int(height), int(width)
        self.rng = rng
        fy = (np.arange(height) + 0.5) / cell_px
        fx = (np.arange(width) + 0.5) / cell_px
        self.lattice = (int(np.floor(fy[-1])) + 2, int(np.floor(fx[-1])) + 2)  # lattice points along rows, columns
        ly, lx = self.lattice
        k = ly * lx
        iy, ix = np.floor(fy).astype(int), np.floor(fx).astype(int)
        oy, ox = fy - iy, fx - ix  # offsets inside the cell
        wy1, wx1 = _fade(oy), _fade(ox)
        p = height * width
        bx, by, b1 = np.zeros((k, p)), np.zeros((k, p)), np.zeros((k, p))
        rows, cols = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
        pix = (rows * width + cols).ravel()
        for dy in (0, 1):
            for dx in (0, 1):
                w = (wy1 if dy else 1 - wy1)[:, None] * (wx1 if dx else 1 - wx1)[None, :]
                corner = ((iy + dy)[:, None] * lx + (ix + dx)[None, :]).ravel()
                # the x-y part of the gradient dot product; the time part is added per field in `sample`
                np.add.at(bx, (corner, pix), (w * (ox - dx)[None, :]).ravel())
                np.add.at(by, (corner, pix), (w * (oy - dy)[:, None]).ravel())
                np.add.at(b1, (corner, pix), w.ravel())
        self._basis = np.concatenate([bx, by, b1]).astype(np.float32)  # (3K, P)
        # per-pixel sums for the exact variance: sum_k (Bx^2 + By^2) and sum_k B1^2
        self._var_xy = (bx ** 2 + by ** 2).sum(0).astype(np.float32)
        self._var_t = (b1 ** 2).sum(0).astype(np.float32)
        self._basis2 = np.concatenate([self._basis, self._basis])  # both time slices stacked
        self.grad = np.zeros((self.num_fields, 2, k, 3), dtype=np.float32)  # two time slices of unit gradients
        self.t = np.zeros(self.num_fields)  # time inside the current slice, [0, 1)
        self.reset(np.arange(self.num_fields))

    def reset(self, ids: np.ndarray) -> None:
        """Fresh lattices and a random time phase for the given fields."""
        ids = np.asarray(ids, dtype=np.int64).ravel()
        self.grad[ids] = _unit_vectors(self.rng, (len(ids), 2, self.grad.shape[2]))
        self.t[ids] = self.rng.random(len(ids))

    def advance(self, ids: np.ndarray, dt: float) -> None:
        """Move the given fields `dt` lattice units forward in time, drawing new slices as integers are crossed."""
        ids = np.asarray(ids, dtype=np.int64).ravel()
        t = self.t[ids] + dt
        while True:
            cross = t >= 1.0
            if not cross.any():
                break
            sel = ids[cross]
            self.grad[sel, 0] = self.grad[sel, 1]
            self.grad[sel, 1] = _unit_vectors(self.rng, (len(sel), self.grad.shape[2]))
            t[cross] -= 1.0
        self.t[ids] = t

    def sample(self, ids: np.ndarray) -> np.ndarray:
        """Unit-variance noise of the given fields at their current time -> (len(ids), height, width) float32."""
        ids = np.asarray(ids, dtype=np.int64).ravel()
        t = self.t[ids]
        wt1 = _fade(t)
        coefs, var_a, var_b = [], 0.0, 0.0
        for dt, wt in ((0, 1 - wt1), (1, wt1)):
            g = self.grad[ids, dt]  # (F, K, 3)
            # time interpolation folded into the coefficients, so both slices share one matmul
            coefs.append(wt[:, None] * np.concatenate([g[..., 0], g[..., 1], g[..., 2] * (t - dt)[:, None]], axis=1))
            var_a = var_a + wt ** 2 / 3.0
            var_b = var_b + wt ** 2 * (t - dt) ** 2 / 3.0
        out = np.concatenate(coefs, axis=1).astype(np.float32) @ self._basis2
        var = var_a.astype(np.float32)[:, None] * self._var_xy + var_b.astype(np.float32)[:, None] * self._var_t
        out /= np.sqrt(np.maximum(var, 1e-12, out=var), out=var)
        return out.reshape(len(ids), self.height, self.width)
