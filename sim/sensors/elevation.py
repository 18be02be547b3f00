"""Elevation maps around the base (Table 1's Em): base height minus terrain height on a yaw-aligned grid.

The grid follows the base heading but not its roll and pitch (a 2.5-D map is gravity-aligned). Points are ordered
row-major over `spec.shape`: x (forward) is the slow axis from -length_x/2 to +length_x/2, y (left) the fast one.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim.layout import ElevationGridSpec

HEIGHT_CLIP = (-1.5, 1.5)  # m; beyond this a relative height only says "far above / far below"


def grid_points(spec: ElevationGridSpec) -> np.ndarray:
    """(nx * ny, 2) xy offsets in the base yaw frame, x forward, row-major over spec.shape."""
    nx, ny = spec.shape
    x = (np.arange(nx) - (nx - 1) / 2) * spec.resolution
    y = (np.arange(ny) - (ny - 1) / 2) * spec.resolution
    gx, gy = np.meshgrid(x, y, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel()], -1)


def sample_elevation(height_fn: Callable[[np.ndarray], np.ndarray], base_pos: np.ndarray, yaw: np.ndarray,
                     spec: ElevationGridSpec, clip: tuple[float, float] = HEIGHT_CLIP) -> np.ndarray:
    """(N, 3) base positions, (N,) yaw -> (N, nx, ny) float32: base z minus terrain height, clipped to `clip`.

    `height_fn` maps world xy (..., 2) to terrain heights (...,) — the world's top-surface sampler.
    """
    base_pos = np.asarray(base_pos, dtype=np.float64)
    n = len(base_pos)
    yaw = np.asarray(yaw, dtype=np.float64).reshape(n)
    pts = grid_points(spec)  # (P, 2)
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    wx = base_pos[:, 0:1] + c * pts[None, :, 0] - s * pts[None, :, 1]
    wy = base_pos[:, 1:2] + s * pts[None, :, 0] + c * pts[None, :, 1]
    heights = np.asarray(height_fn(np.stack([wx, wy], -1)))  # (N, P)
    rel = np.clip(base_pos[:, 2:3] - heights, *clip)
    return rel.reshape(n, *spec.shape).astype(np.float32)
