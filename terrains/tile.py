"""The Tile: one terrain patch, the single source of truth for collision, ray casting and the task.

Geometry is a height field plus oriented boxes. MuJoCo collision (one hfield + box geoms), the triangle mesh used
by Embree, and the top-surface raster used for elevation maps are all derived from these two fields, so they cannot
drift apart. Frame: tile-local, origin at the tile centre, x forward along the course, z up, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

TILE_SIZE = 8.0  # m, ANYmal scale (legged_gym uses 8 m tiles)
RESOLUTION = 0.05  # m per height-field cell; < foot diameter so stones and beam edges are resolved


@dataclass(frozen=True)
class Box:
    """An oriented box: centre (x, y, z), half extents (hx, hy, hz), rotation about z (rad)."""

    center: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float = 0.0

    @property
    def top(self) -> float:
        return self.center[2] + self.half[2]

    @property
    def bottom(self) -> float:
        return self.center[2] - self.half[2]


@dataclass(frozen=True)
class Goal:
    """Position command of the paper (r*, psi*, t*): target xyz on the ground, heading, seconds to reach it."""

    position: tuple[float, float, float]
    heading: float
    time: float


@dataclass(frozen=True)
class Spawn:
    """Start pose: xyz on the ground (the env adds the base height) and yaw."""

    position: tuple[float, float, float]
    yaw: float


@dataclass
class Tile:
    """One terrain patch at one difficulty.

    heights[i, j] is the ground height at x = -size/2 + i*resolution, y = -size/2 + j*resolution, so the array has
    shape (round(size/resolution)+1,)*2. spawns[k] pairs with goals[k].
    """

    name: str
    difficulty: float
    heights: np.ndarray
    boxes: list[Box] = field(default_factory=list)
    spawns: list[Spawn] = field(default_factory=list)
    goals: list[Goal] = field(default_factory=list)
    size: float = TILE_SIZE
    resolution: float = RESOLUTION

    def __post_init__(self) -> None:
        n = int(round(self.size / self.resolution)) + 1
        if self.heights.shape != (n, n):
            raise ValueError(f"tile {self.name!r}: heights must be {(n, n)}, got {self.heights.shape}")
        if not np.all(np.isfinite(self.heights)):
            raise ValueError(f"tile {self.name!r}: heights contain NaN or inf")
        if len(self.spawns) != len(self.goals) or not self.spawns:
            raise ValueError(f"tile {self.name!r}: needs >= 1 spawn and exactly one goal per spawn")

    @property
    def grid(self) -> np.ndarray:
        """1-D coordinates of the height-field samples along x (and y)."""
        return -self.size / 2 + self.resolution * np.arange(self.heights.shape[0])
