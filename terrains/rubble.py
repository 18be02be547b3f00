"""Procedural rubble: scan-like triangle meshes (a ground sheet plus a heap of boulders and concrete slabs) for tests,
demos and the `rubble` / default `scan` terrains. Real scans of search-and-rescue sites are not redistributable;
these meshes exercise the same import path (terrains/scan.py) a user's .ply/.obj/.stl takes.

| parameter     | difficulty 0 | difficulty 1 | note                                                   |
|---------------|--------------|--------------|--------------------------------------------------------|
| heap height   | 0.20 m       | 0.80 m       | cosine ridge across the course, x ∈ [-1.8, 1.8]         |
| chunk size    | 0.20 m       | 0.45 m       | boulder radius / half slab length, ×U(0.6, 1.4)         |
| slab tilt     | 0.10 rad     | 0.50 rad     | max roll/pitch of slabs                                |
| lintels       | 0            | 0            | set `lintels` > 0 for slabs on pillars (overhangs)      |

Chunks are randomly deformed icospheres (boulders) and boxes (slabs), closed but overlapping, like a scan's skin.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from terrains.base import Range, check_difficulty, lerp
from terrains.tile import TILE_SIZE

if TYPE_CHECKING:
    import trimesh


class RubbleConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    heap_height_range: Range = (0.20, 0.80)
    chunk_size_range: Range = (0.20, 0.45)
    slab_tilt_range: Range = (0.10, 0.50)
    heap_x: Range = (-1.8, 1.8)
    coverage: float = Field(2.0, gt=0)  # chunk footprint area / heap area
    slab_fraction: float = Field(0.3, ge=0, le=1)
    lintels: int = Field(0, ge=0, le=8)  # slabs on two pillars across the course, each over one lane
    lintel_clearance: float = Field(0.6, gt=0)
    ground_size: float = Field(TILE_SIZE, gt=0)


@functools.lru_cache(maxsize=1)
def _unit_shapes() -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """(vertices, faces) of a unit icosphere and of a unit cube, built once (trimesh objects are slow to create)."""
    import trimesh

    ico, cube = trimesh.creation.icosphere(subdivisions=1), trimesh.creation.box()
    return (np.asarray(ico.vertices), np.asarray(ico.faces)), (np.asarray(cube.vertices), np.asarray(cube.faces))


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    import trimesh

    return trimesh.transformations.euler_matrix(roll, pitch, yaw, "sxyz")[:3, :3]


def box_part(extents, center) -> tuple[np.ndarray, np.ndarray]:
    v, f = _unit_shapes()[1]
    return v * np.asarray(extents) + np.asarray(center), f


def rubble_mesh(difficulty: float, rng: np.random.Generator, cfg: RubbleConfig | None = None) -> trimesh.Trimesh:
    """One scan-like mesh in the tile frame (z up, ground at z = 0), ~8 x 8 m."""
    d = check_difficulty(difficulty)
    cfg = cfg or RubbleConfig()
    height, size, tilt = (lerp(cfg.heap_height_range, d), lerp(cfg.chunk_size_range, d),
                          lerp(cfg.slab_tilt_range, d))
    lo, hi = cfg.heap_x
    cx, half = (lo + hi) / 2, (hi - lo) / 2
    g = cfg.ground_size / 2
    (ico_v, ico_f), (cube_v, cube_f) = _unit_shapes()
    parts = [(np.array([[-g, -g, 0], [g, -g, 0], [g, g, 0], [-g, g, 0]], float), np.array([[0, 1, 2], [0, 2, 3]]))]
    count = int(np.ceil(cfg.coverage * (hi - lo) * cfg.ground_size / (np.pi * size**2)))
    pile = Pile(cfg.ground_size)
    for _ in range(count):
        r = size * rng.uniform(0.6, 1.4)
        x = rng.uniform(lo + r, hi - r) if hi - lo > 2 * r else cx
        y = rng.uniform(-g, g)
        ridge = height * np.cos(0.5 * np.pi * (x - cx) / half)
        if rng.random() < cfg.slab_fraction:  # a concrete slab, tilted
            v = cube_v * (2 * r, r * rng.uniform(0.8, 1.6), rng.uniform(0.08, 0.15))
            v, f = v @ rotation(*rng.uniform(-tilt, tilt, 2), rng.uniform(0, np.pi)).T, cube_f
        else:  # a lumpy boulder: a randomly scaled icosphere
            v = ico_v * radius_scale(rng, r) * rng.uniform(0.85, 1.15, (len(ico_v), 1))
            v, f = v @ rotation(0.0, 0.0, rng.uniform(0, np.pi)).T, ico_f
        # drop it onto the heap: it rests (sunk a little) on what is already there, never above the ridge
        lo_z, hi_z = v[:, 2].min(), v[:, 2].max()
        rest = min(pile.support(x, y, r), max(ridge - (hi_z - lo_z), 0.0))
        dz = rest - lo_z - 0.25 * (hi_z - lo_z)
        pile.add(x, y, r, hi_z + dz)
        parts.append((v + (x, y, dz), f))
    lanes = np.linspace(-2.4, 2.4, max(cfg.lintels, 1))
    for y in lanes[: cfg.lintels]:  # a slab on two pillars: an overhang the hfield alone cannot hold
        c = cfg.lintel_clearance
        x = rng.uniform(-2.0, -1.8)  # at the foot of the heap, clear of the spawn patch
        parts.append(box_part((0.6, 1.2, 0.12), (x, y, c + 0.06)))
        parts += [box_part((0.1, 0.1, c), (x, y + dy, c / 2)) for dy in (-0.55, 0.55)]
    return join_parts(parts)


def join_parts(parts: list[tuple[np.ndarray, np.ndarray]]) -> trimesh.Trimesh:
    """One mesh of (vertices, faces) parts, left overlapping as a scan's skin is."""
    import trimesh

    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    return trimesh.Trimesh(vertices=np.concatenate([v for v, _ in parts]),
                           faces=np.concatenate([f + o for (_, f), o in zip(parts, offsets)]), process=False)


def radius_scale(rng: np.random.Generator, r: float) -> np.ndarray:
    """Per-axis radii of an ellipsoidal boulder of nominal radius r."""
    return r * rng.uniform(0.6, 1.4, 3)


class Pile:
    """Coarse (0.1 m) height raster of the heap so far, for resting each new chunk on the previous ones."""

    def __init__(self, size: float, cell: float = 0.1):
        self.cell, self.half = cell, size / 2
        self.z = np.zeros((int(size / cell) + 1,) * 2)

    def _window(self, x: float, y: float, r: float):
        i0, i1 = (int(np.clip((v + self.half) / self.cell, 0, len(self.z) - 1)) for v in (x - r, x + r))
        j0, j1 = (int(np.clip((v + self.half) / self.cell, 0, len(self.z) - 1)) for v in (y - r, y + r))
        return slice(i0, i1 + 1), slice(j0, j1 + 1)

    def support(self, x: float, y: float, r: float) -> float:
        return float(self.z[self._window(x, y, 0.5 * r)].max())

    def add(self, x: float, y: float, r: float, top: float) -> None:
        w = self._window(x, y, 0.7 * r)
        self.z[w] = np.maximum(self.z[w], top)


def save_rubble(path: str | Path, difficulty: float = 0.7, seed: int = 0, cfg: RubbleConfig | None = None) -> Path:
    """Write a rubble mesh to .ply/.obj/.stl (format from the suffix) — a stand-in scan for demos and tests."""
    path = Path(path)
    rubble_mesh(difficulty, np.random.default_rng(seed), cfg).export(path)
    return path
