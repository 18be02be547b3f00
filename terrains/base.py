"""What every terrain generator shares: the difficulty check, `*_range` interpolation, the course layout config and the
spawn/goal (task) construction.

A `*_range` field is `(value at difficulty 0, value at difficulty 1)`; values in between are linear. Ranges may
decrease (e.g. table clearance), so they are not required to be ordered. A `*_bounds` field is `(low, high)` of a
uniform random draw that does not depend on difficulty (placement jitter).
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

from terrains.mesh import surface_at
from terrains.tile import RESOLUTION, TILE_SIZE, Box, Goal, Spawn, Tile

Range = tuple[float, float]
Difficulty = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
_DIFFICULTY = TypeAdapter(Difficulty)


def check_difficulty(difficulty: float) -> float:
    """Difficulty in [0, 1]; anything else raises pydantic's ValidationError (a ValueError)."""
    return float(_DIFFICULTY.validate_python(difficulty))


def lerp(value_range: Range, difficulty: float) -> float:
    lo, hi = value_range
    return float(lo + difficulty * (hi - lo))


class TerrainConfig(BaseModel):
    """Course layout shared by all generators: the course runs along +x, one spawn/goal pair per lane (y)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    lanes: tuple[float, ...] = Field((-2.4, -0.8, 0.8, 2.4), min_length=1)  # y of each spawn/goal pair, m
    spawn_x: float = -2.75  # m, on the flat start patch
    goal_x: float = 2.75  # m, on the flat patch beyond the obstacle
    spawn_yaw_bounds: Range = (-0.3, 0.3)  # rad, uniform draw per spawn
    goal_heading_bounds: Range = (-0.3, 0.3)  # rad, uniform draw per goal
    speed: float = Field(0.8, gt=0)  # m/s used to size t*
    time_margin: float = Field(2.0, ge=0)  # s added to distance / speed


def finish(name: str, difficulty: float, heights: np.ndarray, boxes: list[Box], cfg: TerrainConfig,
           rng: np.random.Generator, spawn_xy: list[tuple[float, float]] | None = None,
           goal_xy: list[tuple[float, float]] | None = None, extra_time: float = 0.0) -> Tile:
    """Build the Tile: spawn and goal z from the top surface (what the robot stands on), random yaw/heading,
    t* = distance / speed + margin (+ extra_time for slow skills such as climbing)."""
    spawn_xy = spawn_xy if spawn_xy is not None else [(cfg.spawn_x, y) for y in cfg.lanes]
    goal_xy = goal_xy if goal_xy is not None else [(cfg.goal_x, y) for y in cfg.lanes]
    s_xy, g_xy = np.asarray(spawn_xy, float), np.asarray(goal_xy, float)
    s_z = surface_at(heights, boxes, s_xy, TILE_SIZE, RESOLUTION)
    g_z = surface_at(heights, boxes, g_xy, TILE_SIZE, RESOLUTION)
    spawns, goals = [], []
    for k in range(len(s_xy)):
        spawns.append(Spawn(position=(float(s_xy[k, 0]), float(s_xy[k, 1]), float(s_z[k])),
                            yaw=float(rng.uniform(*cfg.spawn_yaw_bounds))))
        distance = math.dist((*s_xy[k], s_z[k]), (*g_xy[k], g_z[k]))
        t_star = distance / cfg.speed + cfg.time_margin + extra_time
        goals.append(Goal(position=(float(g_xy[k, 0]), float(g_xy[k, 1]), float(g_z[k])),
                          heading=float(rng.uniform(*cfg.goal_heading_bounds)), time=round(float(t_star), 2)))
    return Tile(name=name, difficulty=difficulty, heights=heights, boxes=list(boxes), spawns=spawns, goals=goals)
