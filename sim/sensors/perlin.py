"""Slowly evolving Perlin noise for the depth-hole step: 3-D gradient noise over (image row, image column, time).

Every field (one per env and camera) has its own random gradient lattice. Time is the third lattice axis; only the
two time slices that bracket the current time are stored, and a fresh slice is drawn when time crosses an integer,
so the noise evolves forever yet is continuous in time (consecutive frames have nearly the same holes).

The fade-weighted interpolation is separable: with per-axis weight matrices Wy (H, Ly), Wx (W, Lx) and their
offset-weighted twins, a field whose (time-interpolated) lattice gradients are Gx, Gy, Gt (Ly, Lx) is
`Wy Gx WxO^T + WyO Gy Wx^T + Wy Gt Wx^T`, so F fields cost two small matmuls (~10x fewer flops than one dense
lattice-to-pixel map, and the two time slices are summed before any pixel is touched).
The noise is divided by its exact per-pixel standard deviation (gradients are random unit vectors, E[g g^T] = I/3),
so thresholds are in sigmas and holes are equally likely everywhere in the image, including on lattice points.
"""

from __future__ import annotations

import numpy as np


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6 - 15) + 10)


def unit_vectors(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    v = rng.standard_normal((*shape, 3))
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def axis_weights(n: int, cell_px: float) -> tuple[np.ndarray, np.ndarray]:
    """For n pixel centres on one axis: fade weights (n, L) of the lattice points and the same times the offset
    from each point (the gradient's lever arm); L = lattice points on the axis, two non-zeros per row."""
    f = (np.arange(n) + 0.5) / cell_px
    i = np.floor(f).astype(int)
    o = f - i  # offset inside the cell
    w1 = _fade(o)
    lat = int(i[-1]) + 2
    w, wo = np.zeros((n, lat)), np.zeros((n, lat))
    rows = np.arange(n)
    w[rows, i], w[rows, i + 1] = 1 - w1, w1
    wo[rows, i], wo[rows, i + 1] = (1 - w1) * o, w1 * (o - 1)
    return w, wo


class PerlinField:
    """`num_fields` independent noise images of `height` x `width` pixels; lattice cells are `cell_px` pixels wide."""

    def __init__(self, num_fields: int, height: int, width: int, cell_px: float, rng: np.random.Generator) -> None:
        if cell_px <= 0:
            raise ValueError(f"PerlinField: cell_px must be > 0, got {cell_px}")
        self.num_fields, self.height, self.width = int(num_fields), int(height), int(width)
        self.cell_px = float(cell_px)
        self.rng = rng
        wy, wyo = axis_weights(self.height, cell_px)
        wx, wxo = axis_weights(self.width, cell_px)
        self.lattice = (wy.shape[1], wx.shape[1])  # lattice points along rows, columns
        k = wy.shape[1] * wx.shape[1]
        self._left = np.concatenate([wy, wyo], axis=1).astype(np.float32)  # (H, 2 Ly): [Wy | WyO]
        self._right = np.stack([wxo.T, wx.T]).astype(np.float32)  # (2, Lx, W): [WxO^T, Wx^T]
        # exact per-pixel variance parts: sum_k (Bx^2 + By^2) and sum_k B1^2 (each B is a product of axis weights)
        sy, syo, sx, sxo = ((a ** 2).sum(1) for a in (wy, wyo, wx, wxo))
        self._var_xy = (np.outer(sy, sxo) + np.outer(syo, sx)).ravel().astype(np.float32)
        self._var_t = np.outer(sy, sx).ravel().astype(np.float32)
        self.grad = np.zeros((self.num_fields, 2, k, 3), dtype=np.float32)  # two time slices of unit gradients
        self.t = np.zeros(self.num_fields)  # time inside the current slice, [0, 1)
        self.reset(np.arange(self.num_fields))

    def reset(self, ids: np.ndarray) -> None:
        """Fresh lattices and a random time phase for the given fields."""
        ids = np.asarray(ids, dtype=np.int64).ravel()
        self.grad[ids] = unit_vectors(self.rng, (len(ids), 2, self.grad.shape[2]))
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
            self.grad[sel, 1] = unit_vectors(self.rng, (len(sel), self.grad.shape[2]))
            t[cross] -= 1.0
        self.t[ids] = t

    def sample(self, ids: np.ndarray) -> np.ndarray:
        """Unit-variance noise of the given fields at their current time -> (len(ids), height, width) float32."""
        ids = np.asarray(ids, dtype=np.int64).ravel()
        f, (ly, lx), h, w = len(ids), self.lattice, self.height, self.width
        t = self.t[ids]
        wt1 = _fade(t)
        wt = np.stack([1 - wt1, wt1], 1)  # (F, 2) time weights of the two slices
        # time interpolation folded into the lattice gradients: the t part is weighted by the offset (t - slice)
        scale = np.repeat(wt[:, :, None], 3, axis=2)  # (F, 2, 3)
        scale[:, :, 2] *= np.stack([t, t - 1], 1)
        g = np.einsum("fsc,fskc->cfk", scale.astype(np.float32), self.grad[ids]).reshape(3, f, ly, lx)
        # Stacked per-field matmuls: each is tiny, so BLAS runs it on the calling thread. One big product is split over
        # OpenBLAS threads, which measured 10-20x slower whenever the other core is busy (the simulation's threads).
        x_part = g[0] @ self._right[0]  # (F, Ly, W): Gx WxO^T
        yt_part = g[1:] @ self._right[1]  # (2, F, Ly, W): Gy Wx^T, Gt Wx^T
        # [Wy | WyO] against [Gx WxO^T + Gt Wx^T ; Gy Wx^T]
        out = self._left @ np.concatenate([x_part + yt_part[1], yt_part[0]], axis=1)  # (F, H, W)
        var_a = ((wt ** 2).sum(1) / 3.0).astype(np.float32)
        var_b = ((wt[:, 0] ** 2 * t ** 2 + wt[:, 1] ** 2 * (t - 1) ** 2) / 3.0).astype(np.float32)
        std = var_a[:, None] * self._var_xy
        std += var_b[:, None] * self._var_t
        np.sqrt(np.maximum(std, 1e-12, out=std), out=std)
        out = out.reshape(f, h * w)
        out /= std
        return out.reshape(f, h, w)
