"""Sparse-foothold expert terrains over a pit: `beams` and `stepping_stones`.

The pit spans x ∈ [-2, 2] over the full width; missing a foothold means falling in (a failure, not a detour).

| terrain          | parameter       | difficulty 0 | difficulty 1 | note                                        |
|------------------|-----------------|--------------|--------------|---------------------------------------------|
| beams            | beam width      | 1.00 m       | 0.20 m       | one beam per lane, top at ground level       |
| beams            | lateral offset  | 0.00 m       | 0.40 m       | beam end shifted ±offset in y (random sign)  |
| beams            | pit depth       | 0.50 m       | 1.00 m       |                                             |
| stepping_stones  | stone side      | 0.80 m       | 0.30 m       | square boxes on a jittered grid (at least)   |
| stepping_stones  | gap             | 0.05 m       | 0.35 m       | between neighbouring stones                  |
| stepping_stones  | height jitter   | 0.00 m       | ±0.10 m      | per stone                                    |
| stepping_stones  | position jitter | 0.00 m       | ±0.05 m      | per stone, in x and y                        |
| stepping_stones  | pit depth       | 0.50 m       | 1.00 m       |                                             |
"""

from __future__ import annotations

import numpy as np

from terrains.base import Range, TerrainConfig, check_difficulty, finish, lerp
from terrains.shapes import Canvas
from terrains.tile import Tile


class BeamsConfig(TerrainConfig):
    # the first row 1 m wide: on 0.6 m beams the walk and stepping-stones experts fell off in every episode, within
    # 1.5-3 s of the start, and an expert trained from the latter for 150 iterations never crossed
    width_range: Range = (1.00, 0.20)
    offset_range: Range = (0.0, 0.40)
    pit_depth_range: Range = (0.50, 1.00)
    pit_x: Range = (-2.0, 2.0)


def beams(difficulty: float, rng: np.random.Generator, cfg: BeamsConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or BeamsConfig()
    c = Canvas()
    c.h[c.rect(*cfg.pit_x)] = -lerp(cfg.pit_depth_range, d)
    half_width, offset = lerp(cfg.width_range, d) / 2, lerp(cfg.offset_range, d)
    x0, x1 = cfg.pit_x[0] - 0.1, cfg.pit_x[1] + 0.1  # reach into both patches
    goals = []
    for y in cfg.lanes:
        y_end = y + offset * rng.choice((-1.0, 1.0))
        m = c.segment((x0, y), (x1, y_end), half_width)
        c.h[m] = 0.0
        goals.append((cfg.goal_x, y_end))
    return finish("beams", d, c.h, [], cfg, rng, goal_xy=goals, extra_time=1.5)


class SteppingStonesConfig(TerrainConfig):
    stone_range: Range = (0.80, 0.30)
    gap_range: Range = (0.05, 0.35)
    height_jitter_range: Range = (0.0, 0.10)
    pos_jitter_range: Range = (0.0, 0.05)
    pit_depth_range: Range = (0.50, 1.00)
    pit_x: Range = (-2.0, 2.0)


def stepping_stones(difficulty: float, rng: np.random.Generator, cfg: SteppingStonesConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or SteppingStonesConfig()
    c = Canvas()
    stones: list = []  # boxes: a height field's gaps are V grooves that trap the feet (Canvas.stones)
    c.stones(c.rect(*cfg.pit_x), cfg.pit_x, lerp(cfg.stone_range, d), lerp(cfg.gap_range, d),
             lerp(cfg.pit_depth_range, d), rng, height_jitter=lerp(cfg.height_jitter_range, d),
             pos_jitter=lerp(cfg.pos_jitter_range, d), boxes=stones)
    return finish("stepping_stones", d, c.h, stones, cfg, rng, extra_time=1.5)
