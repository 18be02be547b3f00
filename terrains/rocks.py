"""Boulder terrains: `rock_pile` (expert: climb over a heap of boulders) and `arranged_rocks` (unseen: a regular grid
of rocks, the paper's evaluation-only terrain).

Boulders are upper halves of random ellipsoids stamped into the height field (the 2.5-D ground MuJoCo collides with).
The rock pile's easiest row is a low heap (0.10 m): at 0.30 m, its first row before, the walk expert fell in 78 % of
its episodes and an expert trained from it for 300 iterations never succeeded, so its curriculum had no row to start
on.

| terrain        | parameter        | difficulty 0 | difficulty 1 | note                                           |
|----------------|------------------|--------------|--------------|------------------------------------------------|
| rock_pile      | pile height      | 0.10 m       | 1.00 m       | cosine ridge across the course, x ∈ [-1.8, 1.8] |
| rock_pile      | boulder radius   | 0.25 m       | 0.45 m       | ×U(0.7, 1.3) per axis, random yaw              |
| arranged_rocks | rock height      | 0.10 m       | 0.45 m       | ×U(0.8, 1.2) per rock                          |
| arranged_rocks | rock radius      | 0.20 m       | 0.30 m       | grid pitch 0.7 m over x ∈ [-2, 2]              |
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from terrains.base import Range, TerrainConfig, check_difficulty, finish, lerp
from terrains.shapes import Canvas
from terrains.tile import Tile


class RockPileConfig(TerrainConfig):
    pile_height_range: Range = (0.10, 1.00)
    rock_radius_range: Range = (0.25, 0.45)
    pile_x: Range = (-1.8, 1.8)
    coverage: float = Field(1.5, gt=0)  # boulder footprint area / pile area
    core_fraction: float = Field(0.5, ge=0, le=1)  # smooth core under the boulders, fraction of the ridge height


def _ridge(x: np.ndarray, x_lo: float, x_hi: float, height: float) -> np.ndarray:
    cx, half = (x_lo + x_hi) / 2, (x_hi - x_lo) / 2
    return np.where(np.abs(x - cx) < half, height * np.cos(0.5 * np.pi * (x - cx) / half), 0.0)


def rock_pile(difficulty: float, rng: np.random.Generator, cfg: RockPileConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or RockPileConfig()
    c = Canvas()
    height, radius = lerp(cfg.pile_height_range, d), lerp(cfg.rock_radius_range, d)
    lo, hi = cfg.pile_x
    c.h = np.maximum(c.h, cfg.core_fraction * _ridge(c.X, lo, hi, height))
    count = int(np.ceil(cfg.coverage * (hi - lo) * c.size / (np.pi * radius**2)))
    for _ in range(count):
        rx, ry = radius * rng.uniform(0.7, 1.3, 2)
        rz = radius * rng.uniform(0.5, 1.0)
        r = max(rx, ry)
        cx = rng.uniform(lo + r, hi - r) if hi - lo > 2 * r else (lo + hi) / 2  # keep the patches flat
        cy = rng.uniform(-c.size / 2, c.size / 2)
        top = float(_ridge(np.asarray(cx), lo, hi, height))
        c.rock(cx, cy, top - 0.6 * rz, rx, ry, rz, yaw=rng.uniform(0, np.pi))
    return finish("rock_pile", d, c.h, [], cfg, rng, extra_time=1.0 + 2.0 * height)


class ArrangedRocksConfig(TerrainConfig):
    rock_height_range: Range = (0.10, 0.45)
    rock_radius_range: Range = (0.20, 0.30)
    pitch: float = Field(0.7, gt=0)
    field_x: Range = (-2.0, 2.0)
    jitter: float = Field(0.05, ge=0)  # m, position jitter per rock


def arranged_rocks(difficulty: float, rng: np.random.Generator, cfg: ArrangedRocksConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or ArrangedRocksConfig()
    c = Canvas()
    height, radius = lerp(cfg.rock_height_range, d), lerp(cfg.rock_radius_range, d)
    lo, hi = cfg.field_x
    xs = np.arange(lo + radius, hi - radius + 1e-9, cfg.pitch)
    xs += (hi - radius - xs[-1]) / 2  # centre the rows in the field
    ys = cfg.pitch * (np.arange(int(c.size / cfg.pitch) + 1) - int(c.size / cfg.pitch) / 2)
    for i, x in enumerate(xs):
        for y in ys + (cfg.pitch / 2 if i % 2 else 0.0):  # staggered rows
            jx, jy = rng.uniform(-cfg.jitter, cfg.jitter, 2)
            rz = height * rng.uniform(0.8, 1.2)
            c.rock(x + jx, y + jy, 0.0, radius, radius, rz)
    return finish("arranged_rocks", d, c.h, [], cfg, rng, extra_time=1.0)
