"""`parkour_line` (fine-tune set): a track of random obstacles in a row — boxes, gaps, tables, stairs, slopes.

The track x ∈ [-2.5, 2.5] is cut into `num_segments` equal segments; each holds one obstacle drawn uniformly from
`kinds`, centred in its segment and returning to ground level, so any order is passable.

| obstacle | parameter      | difficulty 0 | difficulty 1 | note                               |
|----------|----------------|--------------|--------------|------------------------------------|
| box      | height         | 0.10 m       | 0.60 m       | 0.8 m long: up, then down          |
| gap      | width          | 0.10 m       | 0.70 m       | pit depth 1.0 m                    |
| table    | clearance      | 0.85 m       | 0.50 m       | 0.8 m long top, legs outside lanes |
| stairs   | step height    | 0.05 m       | 0.17 m       | 2 up, 2 down, 0.3 m treads         |
| slope    | angle          | 0.10 rad     | 0.35 rad     | a 1.6 m hill (up, then down)       |
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from terrains.base import Range, TerrainConfig, check_difficulty, finish, lerp
from terrains.obstacles import table_boxes
from terrains.shapes import Canvas
from terrains.tile import Box, Tile

Kind = Literal["box", "gap", "table", "stairs", "slope"]


class ParkourLineConfig(TerrainConfig):
    spawn_x: float = -3.25
    goal_x: float = 3.25
    track_x: Range = (-2.5, 2.5)
    num_segments: int = Field(3, ge=1, le=6)
    kinds: tuple[Kind, ...] = Field(("box", "gap", "table", "stairs", "slope"), min_length=1)
    box_height_range: Range = (0.10, 0.60)
    box_length: float = Field(0.8, gt=0)
    gap_range: Range = (0.10, 0.70)
    gap_depth: float = Field(1.0, gt=0)
    clearance_range: Range = (0.85, 0.50)
    table_length: float = Field(0.8, gt=0)
    table_width: float = Field(7.2, gt=0)
    step_height_range: Range = (0.05, 0.17)
    step_depth: float = Field(0.3, gt=0)
    slope_range: Range = (0.10, 0.35)


def _draw(kind: str, c: Canvas, cx: float, length: float, d: float, cfg: ParkourLineConfig) -> list[Box]:
    if kind == "box":
        c.h[c.rect(cx - cfg.box_length / 2, cx + cfg.box_length / 2)] = lerp(cfg.box_height_range, d)
    elif kind == "gap":
        w = lerp(cfg.gap_range, d)
        c.h[c.rect(cx - w / 2, cx + w / 2)] = -cfg.gap_depth
    elif kind == "table":
        return table_boxes(cx, 0.0, cfg.table_length, cfg.table_width, lerp(cfg.clearance_range, d), 0.08, 0.08, 0.0)
    elif kind == "stairs":
        rise = lerp(cfg.step_height_range, d)
        x0 = c.stairs(cx - 2 * cfg.step_depth, cfg.step_depth, rise, 2)
        c.stairs(x0, cfg.step_depth, -rise, 1, z0=2 * rise)
    else:  # slope: a symmetric hill
        half = length / 2
        peak = half * np.tan(lerp(cfg.slope_range, d))
        c.ramp(cx - half, cx, 0.0, peak)
        c.ramp(cx, cx + half, peak, 0.0)
    return []


def parkour_line(difficulty: float, rng: np.random.Generator, cfg: ParkourLineConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or ParkourLineConfig()
    c = Canvas()
    lo, hi = cfg.track_x
    length = (hi - lo) / cfg.num_segments
    boxes: list[Box] = []
    for k in range(cfg.num_segments):
        kind = cfg.kinds[int(rng.integers(len(cfg.kinds)))]
        boxes += _draw(kind, c, lo + (k + 0.5) * length, length, d, cfg)
    return finish("parkour_line", d, c.h, boxes, cfg, rng, extra_time=1.0 * cfg.num_segments)
