"""Unseen terrains composed of expert obstacles (evaluation only, or the target of repeated fine-tuning):
`gap_climb` (a gap, then a box right behind it) and `climb_down_stones` (spawn on a platform ringed by stepping
stones over a pit).

| terrain           | parameter        | difficulty 0 | difficulty 1 | note                                      |
|-------------------|------------------|--------------|--------------|-------------------------------------------|
| gap_climb         | gap width        | 0.10 m       | 0.60 m       | starts at x ∈ [-1.5, -1.0]                 |
| gap_climb         | landing          | 1.00 m       | 0.30 m       | flat ground between gap and box            |
| gap_climb         | box height       | 0.10 m       | 0.70 m       | box to x = 3.5 m, goal on top              |
| gap_climb         | pit depth        | 0.50 m       | 1.00 m       |                                           |
| climb_down_stones | platform height  | 0.20 m       | 0.70 m       | x ∈ [-3.6, -1.6], |y| ≤ 3.2; spawn on it   |
| climb_down_stones | stone side       | 0.70 m       | 0.35 m       | stones everywhere around the platform      |
| climb_down_stones | gap              | 0.05 m       | 0.30 m       | up to x = 1.8 m, then the goal patch       |
| climb_down_stones | height jitter    | 0.00 m       | ±0.05 m      |                                           |
| climb_down_stones | pit depth        | 0.50 m       | 1.00 m       |                                           |
"""

from __future__ import annotations

import numpy as np

from terrains.base import Range, TerrainConfig, check_difficulty, finish, lerp
from terrains.shapes import Canvas
from terrains.tile import Tile


class GapClimbConfig(TerrainConfig):
    gap_range: Range = (0.10, 0.60)
    landing_range: Range = (1.00, 0.30)
    box_height_range: Range = (0.10, 0.70)
    pit_depth_range: Range = (0.50, 1.00)
    gap_x_bounds: Range = (-1.5, -1.0)
    box_end_x: float = 3.5


def gap_climb(difficulty: float, rng: np.random.Generator, cfg: GapClimbConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or GapClimbConfig()
    c = Canvas()
    x0 = rng.uniform(*cfg.gap_x_bounds)
    x1 = x0 + lerp(cfg.gap_range, d)
    box_x = x1 + lerp(cfg.landing_range, d)
    height = lerp(cfg.box_height_range, d)
    c.h[c.rect(x0, x1)] = -lerp(cfg.pit_depth_range, d)
    c.h[c.rect(box_x, cfg.box_end_x)] = height
    return finish("gap_climb", d, c.h, [], cfg, rng, extra_time=2.0 + 2.0 * height)


class ClimbDownStonesConfig(TerrainConfig):
    platform_height_range: Range = (0.20, 0.70)
    stone_range: Range = (0.70, 0.35)
    gap_range: Range = (0.05, 0.30)
    height_jitter_range: Range = (0.0, 0.05)
    pit_depth_range: Range = (0.50, 1.00)
    platform_x: Range = (-3.6, -1.6)
    platform_half_y: float = 3.2
    stones_end_x: float = 1.8


def climb_down_stones(difficulty: float, rng: np.random.Generator,
                      cfg: ClimbDownStonesConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or ClimbDownStonesConfig()
    c = Canvas()
    platform = c.rect(*cfg.platform_x, -cfg.platform_half_y, cfg.platform_half_y)
    span = (-c.size / 2, cfg.stones_end_x)
    stones: list = []  # boxes: a height field's gaps are V grooves that trap the feet (Canvas.stones)
    c.stones(c.rect(*span) & ~platform, span, lerp(cfg.stone_range, d), lerp(cfg.gap_range, d),
             lerp(cfg.pit_depth_range, d), rng, height_jitter=lerp(cfg.height_jitter_range, d), boxes=stones)
    height = lerp(cfg.platform_height_range, d)
    c.h[platform] = height
    return finish("climb_down_stones", d, c.h, stones, cfg, rng, extra_time=2.0 + height)
