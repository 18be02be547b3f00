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


def _grid_on(spec: ElevationGridSpec, like):
    """grid_points(spec) as a tensor on like's device and dtype, made once per spec and device."""
    key = (spec, like.device, like.dtype)
    if key not in _GRIDS:
        import torch

        _GRIDS[key] = torch.as_tensor(grid_points(spec), dtype=like.dtype, device=like.device)
    return _GRIDS[key]


_GRIDS: dict = {}


def sample_elevation(height_fn: Callable, base_pos, yaw, spec: ElevationGridSpec,
                     clip: tuple[float, float] = HEIGHT_CLIP):
    """(N, 3) base positions, (N,) yaw -> (N, nx, ny) float32: base z minus terrain height, clipped to `clip`. Tensors
    in: a tensor out on their device; numpy in: numpy out.

    `height_fn` maps world xy (..., 2) to terrain heights (...,) — the world's top-surface sampler.
    """
    import torch

    if not isinstance(base_pos, torch.Tensor):
        as_t = lambda a: torch.as_tensor(np.asarray(a, dtype=np.float64))  # noqa: E731
        return sample_elevation(height_fn, as_t(base_pos), as_t(yaw), spec, clip).numpy()
    n = base_pos.shape[0]
    yaw = yaw.reshape(n)
    pts = _grid_on(spec, base_pos)  # (P, 2)
    c, s = yaw.cos()[:, None], yaw.sin()[:, None]
    wx = base_pos[:, 0:1] + c * pts[None, :, 0] - s * pts[None, :, 1]
    wy = base_pos[:, 1:2] + s * pts[None, :, 0] + c * pts[None, :, 1]
    heights = torch.as_tensor(height_fn(torch.stack([wx, wy], -1)), device=base_pos.device)  # (N, P)
    rel = (base_pos[:, 2:3] - heights).clamp(*clip)
    return rel.reshape(n, *spec.shape).float()
