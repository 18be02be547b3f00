"""`walk`: rough ground with a slope and a flight of low steps on the course.

| parameter          | difficulty 0 | difficulty 1 | note                                              |
|--------------------|--------------|--------------|---------------------------------------------------|
| roughness          | ±0.02 m      | ±0.06 m      | uniform noise every 0.1 m over the whole tile     |
| slope              | 0.10 rad     | 0.40 rad     | ramp up to (or down from) the plateau             |
| step height        | 0.05 m       | 0.20 m       | 4 steps of 0.30 m; plateau height = 4 × step      |

The course (x from -2 m) is ramp up → 0.6 m plateau → stairs down, or mirrored (stairs up → ramp down), drawn at
random, so the robot meets slopes and steps in both directions.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from terrains.base import Range, TerrainConfig, check_difficulty, finish, lerp
from terrains.shapes import Canvas
from terrains.tile import Tile


class WalkConfig(TerrainConfig):
    roughness_range: Range = (0.02, 0.06)
    slope_range: Range = (0.10, 0.40)
    step_height_range: Range = (0.05, 0.20)
    step_depth: float = Field(0.30, gt=0)
    num_steps: int = Field(4, ge=1)
    course_start: float = -2.0
    plateau_length: float = Field(0.6, ge=0)
    max_ramp_length: float = Field(2.2, gt=0)


def generate(difficulty: float, rng: np.random.Generator, cfg: WalkConfig | None = None) -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or WalkConfig()
    c = Canvas()
    step = lerp(cfg.step_height_range, d)
    rise = cfg.num_steps * step
    slope = max(lerp(cfg.slope_range, d), 1e-3)
    ramp = min(rise / math.tan(slope), cfg.max_ramp_length)
    x0 = cfg.course_start
    if rng.random() < 0.5:  # ramp up, plateau, stairs down
        c.ramp(x0, x0 + ramp, 0.0, rise)
        x1 = x0 + ramp
        c.h[c.rect(x1, x1 + cfg.plateau_length)] = rise
        c.stairs(x1 + cfg.plateau_length, cfg.step_depth, -step, cfg.num_steps - 1, z0=rise)
    else:  # stairs up, plateau, ramp down
        x1 = c.stairs(x0, cfg.step_depth, step, cfg.num_steps)
        c.h[c.rect(x1, x1 + cfg.plateau_length)] = rise
        x2 = x1 + cfg.plateau_length
        c.ramp(x2, x2 + ramp, rise, 0.0)
    c.rough(lerp(cfg.roughness_range, d), rng)
    return finish("walk", d, c.h, [], cfg, rng, extra_time=1.0)
