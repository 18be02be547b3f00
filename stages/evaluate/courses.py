"""Randomised courses: every roll-out of a cell on its own course (tile geometry, spawn, goal), the same courses for
every policy.

Compiling one MuJoCo world per episode would cost more than the episode, so an evaluation world holds a grid of
`tiles` tiles of the terrain, all at the cell's difficulty, each generated from its own child of the seeded
generator (`sim.world.World.build`), each with its spawn/goal pairs (lanes, yaw and goal drawn with the tile). A
course is one (tile, lane). Episode n of the j-th env of a policy's slice of m envs is roll-out e = n * m + j of the
cell and runs on course e: tile e mod T, lane (e div T) mod lanes. The first T roll-outs therefore stand on T
different tiles and the first T * lanes on different courses, and since the schedule depends only on (j, n), every
policy meets the same course at the same roll-out, whatever the other slices do and whenever its episodes end.
"""

from __future__ import annotations

import numpy as np

MAX_TILES = 100  # tiles a cell's courses are drawn from (the paper's 1000 roll-outs need not compile 1000 tiles)


def default_tiles(episodes: int) -> int:
    """Enough tiles that the first min(episodes, 100) roll-outs each stand on a tile of their own."""
    return max(1, min(episodes, MAX_TILES))


def grid_shape(tiles: int) -> tuple[int, int]:
    """(rows, cols) of a near-square grid with at least `tiles` tiles (a compact world: a smaller ray-casting
    scene and border than one long row)."""
    cols = int(np.ceil(np.sqrt(tiles)))
    return int(np.ceil(tiles / cols)), cols


class CoursePlan:
    """`env.course_plan`: ids -> (rows, cols, lanes) of the episodes those envs start now (see the module doc)."""

    def __init__(self, lanes: np.ndarray, num_envs: int, slice_envs: int):
        self.lanes = np.asarray(lanes, np.int64)  # (rows, cols): spawn/goal pairs of each tile
        self.rows, self.cols = self.lanes.shape
        self.tiles = self.rows * self.cols
        self.m = slice_envs
        self.started = np.zeros(num_envs, np.int64)  # episodes each env has started

    @classmethod
    def for_env(cls, env, slice_envs: int) -> "CoursePlan":
        return cls(env.world._tasks["count"], env.num_envs, slice_envs)

    def restart(self) -> None:
        self.started[:] = 0

    def course(self, e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, col, lane) of roll-outs `e`."""
        e = np.asarray(e, np.int64)
        row, col = np.divmod(e % self.tiles, self.cols)
        return row, col, (e // self.tiles) % self.lanes[row, col]

    def __call__(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ids = np.asarray(ids, np.int64)
        e = self.started[ids] * self.m + ids % self.m
        self.started[ids] += 1
        return self.course(e)

    def distinct(self, counted: np.ndarray) -> int:
        """Distinct courses among a slice's counted roll-outs (`counted[j]`: episodes its env j counted)."""
        counted = np.asarray(counted, np.int64)
        e = np.concatenate([np.arange(n) * self.m + j for j, n in enumerate(counted)]) if counted.size else []
        row, col, lane = self.course(np.asarray(e, np.int64))
        return int(np.unique(np.stack([row, col, lane]), axis=1).shape[1]) if len(e) else 0
