"""The scan family: seeded scan-like meshes of four kinds, split into a training part and a held-out test part.

The paper tests its policies on scans held out from training (*scans-test*). Real scans of such sites are not
redistributable, so a seeded generator makes the family: rubble heaps (terrains/rubble.py, with lintels to pass
under), scattered debris (planks and blocks, some resting on others), uneven slabs (a broken pavement of tilted,
raised slabs) and steps with noise (a flight up and down with ragged edges). Each mesh comes from a seed of its own,
which also picks its kind, and the split is by seed: training meshes have even seeds, test meshes odd ones, so no
test mesh is ever a training mesh. `scan` trains on the training part; `scan_test` (unseen) evaluates on the other.

| parameter             | difficulty 0 | difficulty 1 | note                                            |
|-----------------------|--------------|--------------|-------------------------------------------------|
| debris pieces         | 20           | 60           | planks 0.6–1.6 m long, blocks 0.15–0.4 m        |
| debris height         | 0.04 m       | 0.20 m       | a block's; planks are 0.3–0.6 of it              |
| slab tilt             | 0.05 rad     | 0.30 rad     | roll and pitch of each slab, uniform            |
| slab lift             | 0.05 m       | 0.35 m       | height of a slab's top above the ground, uniform |
| step height           | 0.05 m       | 0.22 m       | 2–4 steps up, a landing, the same steps down     |
| scan noise            | 0.005 m      | 0.015 m      | std of each vertex's height, off the ground sheet |

Every kind keeps its obstacles in x ∈ `course_x`, so the start and goal strips stay walkable.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from terrains.base import Range, lerp
from terrains.mesh import heightfield_mesh
from terrains.rubble import Pile, RubbleConfig, box_part, join_parts, rotation, rubble_mesh
from terrains.tile import TILE_SIZE

if TYPE_CHECKING:
    import trimesh

Part = Literal["train", "test"]
Kind = Literal["rubble", "debris", "slabs", "steps"]
KINDS: tuple[Kind, ...] = ("rubble", "debris", "slabs", "steps")
_SEEDS = 2**31  # seeds drawn per part; the parity of a seed is its part


class ScanFamilyConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    kinds: tuple[Kind, ...] = Field(KINDS, min_length=1, description="Kinds a mesh's seed picks from, uniformly.")
    rubble: RubbleConfig = Field(RubbleConfig(lintels=2, slab_fraction=0.6),
                                 description="The rubble kind's heap (slab-rich, two lintels to pass under).")
    course_x: Range = Field((-1.8, 1.8), description="x span (m) the obstacles lie in; start and goal strips stay "
                                                     "clear.")
    debris_count_range: Range = Field((20, 60), description="Debris pieces on the course.")
    debris_height_range: Range = Field((0.04, 0.20), description="Height of a debris block (m); planks are 0.3-0.6 "
                                                                 "of it.")
    slab_size_bounds: Range = Field((0.7, 1.2), description="Side of a pavement slab (m), uniform.")
    slab_tilt_range: Range = Field((0.05, 0.30), description="Largest roll and pitch of a slab (rad).")
    slab_lift_range: Range = Field((0.05, 0.35), description="Largest height of a slab's top above the ground (m).")
    step_height_range: Range = Field((0.05, 0.22), description="Rise of a step (m), each x U(0.8, 1.2).")
    step_tread_bounds: Range = Field((0.3, 0.5), description="Tread of a step (m), uniform.")
    noise_range: Range = Field((0.005, 0.015), description="Std of the scan noise on each vertex's height (m).")


def mesh_seed(part: Part, rng: np.random.Generator) -> int:
    """A mesh seed of `part`: even for the training part, odd for the test part."""
    return 2 * int(rng.integers(0, _SEEDS)) + (1 if part == "test" else 0)


def part_of(seed: int) -> Part:
    return "test" if seed % 2 else "train"


def family_mesh(seed: int, difficulty: float, cfg: ScanFamilyConfig | None = None) -> tuple[Kind, trimesh.Trimesh]:
    """The family's mesh of `seed` at `difficulty` (tile frame, z up, ground at z = 0), and its kind."""
    cfg = cfg or ScanFamilyConfig()
    rng = np.random.default_rng(seed)
    kind = cfg.kinds[int(rng.integers(len(cfg.kinds)))]
    noise = lerp(cfg.noise_range, difficulty)
    if kind == "steps":
        return kind, _steps(difficulty, rng, cfg, noise)
    if kind == "rubble":
        mesh = rubble_mesh(difficulty, rng, cfg.rubble)
        ground = 4  # rubble_mesh's first part, its ground sheet, has 4 vertices
        mesh.vertices[ground:, 2] += rng.normal(0.0, noise, len(mesh.vertices) - ground)
        return kind, mesh
    parts = _debris(difficulty, rng, cfg) if kind == "debris" else _slabs(difficulty, rng, cfg)
    for v, _ in parts:
        v[:, 2] += rng.normal(0.0, noise, len(v))
    return kind, join_parts([_ground(), *parts])


def draw(part: Part, difficulty: float, rng: np.random.Generator,
         cfg: ScanFamilyConfig | None = None) -> tuple[int, Kind, trimesh.Trimesh]:
    """A mesh of `part`, its seed drawn from `rng`: (seed, kind, mesh)."""
    seed = mesh_seed(part, rng)
    kind, mesh = family_mesh(seed, difficulty, cfg)
    return seed, kind, mesh


def _ground() -> tuple[np.ndarray, np.ndarray]:
    g = TILE_SIZE / 2
    return np.array([[-g, -g, 0], [g, -g, 0], [g, g, 0], [-g, g, 0]], float), np.array([[0, 1, 2], [0, 2, 3]])


def _debris(d: float, rng: np.random.Generator, cfg: ScanFamilyConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    """Planks and blocks strewn over the course, each resting (sunk a little) on what is under it."""
    height, (lo, hi) = lerp(cfg.debris_height_range, d), cfg.course_x
    pile, parts = Pile(TILE_SIZE), []
    for _ in range(int(round(lerp(cfg.debris_count_range, d)))):
        if rng.random() < 0.5:  # a plank
            ext = (rng.uniform(0.6, 1.6), rng.uniform(0.12, 0.3), height * rng.uniform(0.3, 0.6))
        else:  # a block
            side = rng.uniform(0.15, 0.4)
            ext = (side, side * rng.uniform(0.6, 1.0), height * rng.uniform(0.6, 1.4))
        r = 0.5 * max(ext[0], ext[1])
        x, y = rng.uniform(lo + 0.5 * ext[1], hi - 0.5 * ext[1]), rng.uniform(-TILE_SIZE / 2 + r, TILE_SIZE / 2 - r)
        v, f = box_part(ext, (0.0, 0.0, 0.0))
        v = v @ rotation(*rng.uniform(-0.15, 0.15, 2), rng.uniform(0, np.pi)).T
        dz = pile.support(x, y, r) - v[:, 2].min() - 0.2 * ext[2]
        pile.add(x, y, r, v[:, 2].max() + dz)
        parts.append((v + (x, y, dz), f))
    return parts


def _slabs(d: float, rng: np.random.Generator, cfg: ScanFamilyConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    """A broken pavement: rows of slabs across the course, each a block from the ground up to a tilted, raised top
    (no hollow under it, and nothing below the ground: a scan sees no buried part)."""
    tilt, lift, (lo, hi) = lerp(cfg.slab_tilt_range, d), lerp(cfg.slab_lift_range, d), cfg.course_x
    parts, x, g = [], lo, TILE_SIZE / 2
    while hi - x >= 0.3:
        sx = min(rng.uniform(*cfg.slab_size_bounds), hi - x)
        y = -g
        while g - y >= 0.3:
            sy = min(rng.uniform(*cfg.slab_size_bounds), g - y)
            top, gap = rng.uniform(0.0, lift), rng.uniform(0.02, 0.08)
            v, f = box_part((sx - gap, sy - gap, 1.0), (0.0, 0.0, 0.5))  # bottom at z = 0, top at 1
            slope = np.tan(rng.uniform(-tilt, tilt, 2))
            v[:, 2] = np.where(v[:, 2] > 0.5, np.maximum(top + v[:, :2] @ slope, 0.02), -0.01)
            v = v @ rotation(0.0, 0.0, rng.uniform(-0.1, 0.1)).T
            parts.append((v + (x + sx / 2, y + sy / 2, 0.0), f))
            y += sy
        x += sx
    return parts


def _steps(d: float, rng: np.random.Generator, cfg: ScanFamilyConfig, noise: float) -> trimesh.Trimesh:
    """A flight of 2-4 steps up, a landing and the same steps down, with ragged edges and scan noise: one height
    field mesh (a scan sees no underside)."""
    res = 0.05
    xs = -TILE_SIZE / 2 + res * np.arange(int(round(TILE_SIZE / res)) + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    lo, hi = cfg.course_x
    n = int(rng.integers(2, 5))
    treads = rng.uniform(*cfg.step_tread_bounds, n)
    treads *= min(1.0, 0.5 * (hi - lo - 0.6) / treads.sum())  # a landing of >= 0.6 m between the flights
    rises = lerp(cfg.step_height_range, d) * rng.uniform(0.8, 1.2, n)
    knots = np.linspace(-TILE_SIZE / 2, TILE_SIZE / 2, 17)  # an edge wanders every 0.5 m along y
    heights = np.zeros_like(gx)
    up = lo + np.concatenate([[0.0], np.cumsum(treads)[:-1]])
    down = lo + hi - up  # the same steps, mirrored about the landing
    for k in range(n):
        for edge, sign in ((up[k], 1.0), (down[k], -1.0)):
            ragged = np.interp(gy, knots, rng.normal(0.0, 0.04, len(knots)))
            heights += sign * rises[k] * (gx >= edge + ragged)
    heights += rng.normal(0.0, noise, heights.shape)
    return heightfield_mesh(heights, xs[0], xs[0], res)
