"""Single-obstacle expert terrains: `climb`, `climb_down`, `jump`, `low_wall`, `tables`.

Each obstacle spans the full tile width (y), so every lane meets it. Sizes are for ANYmal D (hip ≈ 0.5 m, standing
base ≈ 0.55 m); the peers' small-robot numbers are roughly doubled.

| terrain     | parameter        | difficulty 0 | difficulty 1 | note                                           |
|-------------|------------------|--------------|--------------|------------------------------------------------|
| climb       | box height       | 0.10 m       | 1.00 m       | box from x ∈ [-1.0, -0.5] to 3.5 m; goal on top |
| climb_down  | box height       | 0.10 m       | 1.00 m       | spawn on the box (x -3.5 → [-1.0, -0.5])        |
| jump        | gap width        | 0.10 m       | 1.00 m       | centred at x ∈ [-0.5, 0.5]                      |
| jump        | gap depth        | 0.50 m       | 1.00 m       | a fall, not a step down                         |
| low_wall    | wall height      | 0.10 m       | 0.70 m       | centred at x ∈ [-0.5, 0.5]                      |
| low_wall    | wall thickness   | 0.10 m       | 0.30 m       |                                                |
| tables      | clearance        | 0.85 m       | 0.45 m       | gap under the top; ANYmal's base top ≈ 0.7 m    |
| tables      | table length (x) | 1.00 m       | 2.00 m       | 0.08 m top, 4 legs outside the lanes, yaw ±0.15 |
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from terrains.base import Range, TerrainConfig, check_difficulty, finish, lerp
from terrains.shapes import Canvas
from terrains.tile import Box, Tile


class ClimbConfig(TerrainConfig):
    height_range: Range = (0.10, 1.00)
    edge_x_bounds: Range = (-1.0, -0.5)  # the box face the robot climbs
    far_x: float = 3.5  # where the box ends (climb) / starts (climb_down)


def climb(difficulty: float, rng: np.random.Generator, cfg: ClimbConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or ClimbConfig()
    c = Canvas()
    h = lerp(cfg.height_range, d)
    c.h[c.rect(rng.uniform(*cfg.edge_x_bounds), cfg.far_x)] = h
    return finish("climb", d, c.h, [], cfg, rng, extra_time=1.0 + 2.0 * h)


def climb_down(difficulty: float, rng: np.random.Generator, cfg: ClimbConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or ClimbConfig()
    c = Canvas()
    h = lerp(cfg.height_range, d)
    c.h[c.rect(-cfg.far_x, rng.uniform(*cfg.edge_x_bounds))] = h
    return finish("climb_down", d, c.h, [], cfg, rng, extra_time=1.0 + h)


class JumpConfig(TerrainConfig):
    gap_range: Range = (0.10, 1.00)
    depth_range: Range = (0.50, 1.00)
    center_x_bounds: Range = (-0.5, 0.5)


def jump(difficulty: float, rng: np.random.Generator, cfg: JumpConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or JumpConfig()
    c = Canvas()
    gap, cx = lerp(cfg.gap_range, d), rng.uniform(*cfg.center_x_bounds)
    c.h[c.rect(cx - gap / 2, cx + gap / 2)] = -lerp(cfg.depth_range, d)
    return finish("jump", d, c.h, [], cfg, rng, extra_time=1.0)


class LowWallConfig(TerrainConfig):
    height_range: Range = (0.10, 0.70)  # a lower first row: no expert learned from 0.20 m walls
    thickness_range: Range = (0.10, 0.30)
    center_x_bounds: Range = (-0.5, 0.5)


def low_wall(difficulty: float, rng: np.random.Generator, cfg: LowWallConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or LowWallConfig()
    c = Canvas()
    t, cx = lerp(cfg.thickness_range, d), rng.uniform(*cfg.center_x_bounds)
    c.h[c.rect(cx - t / 2, cx + t / 2)] = lerp(cfg.height_range, d)
    return finish("low_wall", d, c.h, [], cfg, rng, extra_time=1.0)


class TablesConfig(TerrainConfig):
    clearance_range: Range = (0.85, 0.45)  # ground to the underside of the table top
    length_range: Range = (1.0, 2.0)  # along the course
    width: float = Field(7.2, gt=0)  # across the course; legs sit outside the lanes
    thickness: float = Field(0.08, gt=0)
    leg_size: float = Field(0.08, gt=0)
    center_x_bounds: Range = (-0.3, 0.3)
    yaw_bounds: Range = (-0.15, 0.15)


def table_boxes(cx: float, cy: float, length: float, width: float, clearance: float, thickness: float,
                leg: float, yaw: float) -> list[Box]:
    """A table top (a Box whose bottom is `clearance` above z=0) on four corner legs."""
    top = Box(center=(cx, cy, clearance + thickness / 2), half=(length / 2, width / 2, thickness / 2), yaw=yaw)
    c, s = np.cos(yaw), np.sin(yaw)
    legs = []
    for u in (-1, 1):
        for v in (-1, 1):
            lx, ly = u * (length - leg) / 2, v * (width - leg) / 2
            legs.append(Box(center=(cx + c * lx - s * ly, cy + s * lx + c * ly, clearance / 2),
                            half=(leg / 2, leg / 2, clearance / 2), yaw=yaw))
    return [top, *legs]


def tables(difficulty: float, rng: np.random.Generator, cfg: TablesConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or TablesConfig()
    c = Canvas()
    boxes = table_boxes(rng.uniform(*cfg.center_x_bounds), 0.0, lerp(cfg.length_range, d), cfg.width,
                        lerp(cfg.clearance_range, d), cfg.thickness, cfg.leg_size, rng.uniform(*cfg.yaw_bounds))
    return finish("tables", d, c.h, boxes, cfg, rng, extra_time=1.5)
