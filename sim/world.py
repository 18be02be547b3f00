"""The world: terrain tiles on a grid (rows = difficulty levels along x, columns = terrain types along y, legged_gym
style) compiled into ONE MuJoCo hfield plus box geoms, one world-frame triangle mesh (for Embree) and a vectorised
height lookup (for elevation maps).

World frame: the grid's corner is the origin; tile (row, col) is centred at ((row + 0.5) * 8, (col + 0.5) * 8).
A flat border of boxes (top at z = 0) rings the grid. Tiles share their edge samples; tiles keep their edges at or
near z = 0 so neighbours meet.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from terrains.mesh import boxes_mesh, heightfield_mesh, top_surface_raster
from terrains.tile import RESOLUTION, TILE_SIZE, Box, Tile

if TYPE_CHECKING:
    import mujoco
    import trimesh

TERRAIN_RGBA = (0.55, 0.55, 0.5, 1.0)
BOX_RGBA = (0.7, 0.55, 0.4, 1.0)
MESH_FLAT_BLOCK = 8  # cells (0.4 m): exactly flat blocks become 2 triangles in the ray-casting mesh


class WorldConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    terrains: dict[str, float] = Field(min_length=1)  # name -> proportion of columns (config order is kept)
    num_rows: int = Field(10, ge=1)  # difficulty levels
    num_cols: int | None = Field(None, ge=1)  # None: one column per terrain
    difficulty_range: tuple[float, float] = (0.0, 1.0)  # difficulty of the first and last row
    # a terrain's own (first row, last row) difficulty, e.g. laptop-scale obstacle experts mixed with walk (other
    # names are ignored)
    difficulty_ranges: dict[str, tuple[float, float]] = Field(default_factory=dict)
    seed: int = 0  # used when World.build gets no rng
    border: float = Field(10.0, ge=0)  # m of flat ground around the grid
    hfield_base: float = Field(1.0, gt=0)  # m of solid under the lowest hfield point (MuJoCo's size[3])

    @field_validator("terrains")
    @classmethod
    def _known_positive(cls, v: dict[str, float]) -> dict[str, float]:
        from terrains.catalogue import list_terrains

        known = [i.name for i in list_terrains()]
        for name, p in v.items():
            if name not in known:
                raise ValueError(f"unknown terrain {name!r}; available: {', '.join(known)}")
            if not p > 0:
                raise ValueError(f"terrain {name!r}: proportion must be > 0, got {p}")
        return v

    @field_validator("difficulty_range")
    @classmethod
    def _in_unit(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not all(0.0 <= d <= 1.0 for d in v):
            raise ValueError(f"difficulties must lie in [0, 1], got {v}")
        return v

    @field_validator("difficulty_ranges")
    @classmethod
    def _ranges_in_unit(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for name, r in v.items():
            if not all(0.0 <= d <= 1.0 for d in r):
                raise ValueError(f"difficulty_ranges.{name}: difficulties must lie in [0, 1], got {r}")
        return v

    def rows_of(self, terrain: str) -> np.ndarray:
        """The difficulty of each row on `terrain`'s columns."""
        return np.linspace(*self.difficulty_ranges.get(terrain, self.difficulty_range), self.num_rows)

    @model_validator(mode="after")
    def _enough_cols(self) -> WorldConfig:
        if self.num_cols is not None and self.num_cols < len(self.terrains):
            raise ValueError(f"num_cols={self.num_cols} < {len(self.terrains)} terrains: each needs a column")
        return self


def allot_columns(proportions: list[float], num_cols: int) -> np.ndarray:
    """Columns per terrain: proportional (largest remainder), at least one each; sums to num_cols."""
    p = np.asarray(proportions, float)
    quota = p / p.sum() * num_cols
    alloc = np.maximum(1, np.floor(quota)).astype(int)
    while alloc.sum() > num_cols:
        over = np.where(alloc > 1, alloc - quota, -np.inf)
        alloc[int(np.argmax(over))] -= 1
    while alloc.sum() < num_cols:
        alloc[int(np.argmax(quota - alloc))] += 1
    return alloc


@dataclass(frozen=True)
class TaskSample:
    """World-frame spawn poses and goals (r*, psi*, t*) for N robots."""

    spawn_pos: np.ndarray  # (N, 3), z on the ground
    spawn_yaw: np.ndarray  # (N,)
    goal_pos: np.ndarray  # (N, 3)
    goal_heading: np.ndarray  # (N,)
    goal_time: np.ndarray  # (N,) s


class HeightSampler:
    """Vectorised lookup of a height raster (samples at (i*res, j*res)), linear on MuJoCo's hfield triangles: numpy
    for numpy queries and CPU tensors (through a zero-copy view: numpy's gather is the faster one there), torch on a
    GPU. Both kernels compute the same float operations in the same order (tests check them equal bit for bit).

    The 4 corners of every cell are packed into one 16-byte record, so a query costs one random memory access
    instead of three (~3x faster on large worlds: ~4 ms for 256 robots x 322 points on a 10 x 9 world)."""

    def __init__(self, raster: np.ndarray, resolution: float, outside: float = 0.0):
        r = raster.astype(np.float32)
        corners = np.stack([r[:-1, :-1], r[1:, :-1], r[:-1, 1:], r[1:, 1:]], -1)  # h00, h10, h01, h11
        self._cells = np.ascontiguousarray(corners).view(np.complex128).reshape(-1)
        self._device_cells: dict[str, object] = {}  # device -> the records as a complex128 tensor there
        self._shape, self._inv_res, self._outside = raster.shape, 1.0 / resolution, np.float32(outside)

    def __call__(self, xy):
        if type(xy).__module__.startswith("torch"):
            if xy.device.type == "cpu":
                import torch

                return torch.from_numpy(self._numpy(xy.numpy()))
            return self._torch(xy)
        return self._numpy(xy)

    def _numpy(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, float)
        lead = xy.shape[:-1]
        xy = xy.reshape(-1, 2)
        nx, ny = self._shape
        fx, fy = xy[..., 0] * self._inv_res, xy[..., 1] * self._inv_res
        inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
        fx, fy = np.clip(fx, 0.0, nx - 1.0), np.clip(fy, 0.0, ny - 1.0)
        i, j = np.minimum(fx.astype(np.int64), nx - 2), np.minimum(fy.astype(np.int64), ny - 2)
        u, v = (fx - i).astype(np.float32), (fy - j).astype(np.float32)
        c = self._cells[i * (ny - 1) + j].view(np.float32).reshape(-1, 4)
        h00, h10, h01, h11 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        z = np.where(u >= v, h00 + u * (h10 - h00) + v * (h11 - h10), h00 + v * (h01 - h00) + u * (h11 - h01))
        return np.where(inside, z, self._outside).reshape(lead)

    def _torch(self, xy):
        """`_numpy`'s operations on a tensor's device."""
        import torch

        key = str(xy.device)
        if key not in self._device_cells:
            self._device_cells[key] = torch.from_numpy(self._cells).to(xy.device)
        lead = xy.shape[:-1]
        xy = xy.reshape(-1, 2)
        nx, ny = self._shape
        fx, fy = xy[:, 0] * self._inv_res, xy[:, 1] * self._inv_res
        inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
        fx, fy = fx.clamp(0.0, nx - 1.0), fy.clamp(0.0, ny - 1.0)
        i, j = fx.long().clamp(max=nx - 2), fy.long().clamp(max=ny - 2)
        u, v = (fx - i).float(), (fy - j).float()
        c = self._device_cells[key].index_select(0, i * (ny - 1) + j).view(torch.float32).reshape(-1, 4)
        h00, h10, h01, h11 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        z = torch.where(u >= v, h00 + u * (h10 - h00) + v * (h11 - h10), h00 + v * (h01 - h00) + u * (h11 - h01))
        return z.masked_fill(~inside, float(self._outside)).reshape(lead)


class World:
    def __init__(self, cfg: WorldConfig, tiles: list[list[Tile]], terrain_names: list[str], col_terrain: np.ndarray,
                 row_difficulty: np.ndarray):
        self.cfg = cfg
        self._tiles = tiles
        self.terrain_names = terrain_names
        self.col_terrain = col_terrain
        self.row_difficulty = row_difficulty
        self.num_rows, self.num_cols = len(tiles), len(tiles[0])
        self.tile_size, self.resolution = TILE_SIZE, RESOLUTION
        cells = int(round(TILE_SIZE / RESOLUTION))
        hf = np.zeros((self.num_rows * cells + 1, self.num_cols * cells + 1))
        boxes: list[Box] = []
        for r in range(self.num_rows):
            for c in range(self.num_cols):
                t = tiles[r][c]
                hf[r * cells:(r + 1) * cells + 1, c * cells:(c + 1) * cells + 1] = t.heights
                ox, oy = self.origin(r, c)
                boxes += [Box((b.center[0] + ox, b.center[1] + oy, b.center[2]), b.half, b.yaw) for b in t.boxes]
        self.hfield = hf  # world heights[i, j] at (i * res, j * res)
        self.boxes = boxes  # world-frame obstacle boxes (border excluded)
        self.top = top_surface_raster(hf, boxes, 0.0, 0.0, RESOLUTION)
        self.extent = np.array([self.num_rows * TILE_SIZE, self.num_cols * TILE_SIZE])
        self._sampler = HeightSampler(self.top, RESOLUTION)
        self._tasks = self._pack_tasks()

    @classmethod
    def build(cls, cfg: WorldConfig, rng: np.random.Generator | None = None) -> World:
        """Generate every tile (each from its own child of rng, default rng(cfg.seed)) and assemble the world."""
        from terrains.catalogue import generate

        rng = rng if rng is not None else np.random.default_rng(cfg.seed)
        names = list(cfg.terrains)
        num_cols = cfg.num_cols if cfg.num_cols is not None else len(names)
        alloc = allot_columns([cfg.terrains[n] for n in names], num_cols)
        col_terrain = np.repeat(np.arange(len(names)), alloc)
        row_difficulty = np.linspace(*cfg.difficulty_range, cfg.num_rows)
        rows = {n: cfg.rows_of(n) for n in names}
        children = iter(rng.spawn(cfg.num_rows * num_cols))
        tiles = [[generate(names[col_terrain[c]], float(rows[names[col_terrain[c]]][r]), next(children))
                  for c in range(num_cols)] for r in range(cfg.num_rows)]
        return cls(cfg, tiles, names, col_terrain, row_difficulty)

    # --- lookup ---------------------------------------------------------------------------------------------------
    def tile(self, row: int, col: int) -> Tile:
        if not (0 <= row < self.num_rows and 0 <= col < self.num_cols):
            raise IndexError(f"tile ({row}, {col}) outside the {self.num_rows} x {self.num_cols} grid")
        return self._tiles[row][col]

    def origin(self, row: int, col: int) -> np.ndarray:
        """World xy of the tile centre."""
        return np.array([(row + 0.5) * TILE_SIZE, (col + 0.5) * TILE_SIZE])

    def terrain_id(self, name: str) -> int:
        try:
            return self.terrain_names.index(name)
        except ValueError:
            raise ValueError(f"terrain {name!r} is not in this world; it has {', '.join(self.terrain_names)}") from None

    def locate(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the tiles under world points xy (..., 2), clipped to the grid."""
        xy = np.asarray(xy, float)
        rows = np.clip(np.floor(xy[..., 0] / TILE_SIZE), 0, self.num_rows - 1).astype(np.int64)
        cols = np.clip(np.floor(xy[..., 1] / TILE_SIZE), 0, self.num_cols - 1).astype(np.int64)
        return rows, cols

    def heights(self, xy):
        """Top-surface height (box tops included) at world points xy (..., 2), linear on MuJoCo's hfield triangles
        (float32; a tensor on xy's device for a tensor xy). Outside the grid: 0, the border's top."""
        return self._sampler(xy)

    # --- tasks ----------------------------------------------------------------------------------------------------
    def _pack_tasks(self) -> dict[str, np.ndarray]:
        k = max(len(t.spawns) for row in self._tiles for t in row)
        shape = (self.num_rows, self.num_cols, k)
        out = {"count": np.zeros(shape[:2], np.int64), "spawn_pos": np.zeros((*shape, 3)),
               "spawn_yaw": np.zeros(shape), "goal_pos": np.zeros((*shape, 3)), "goal_heading": np.zeros(shape),
               "goal_time": np.zeros(shape)}
        for r in range(self.num_rows):
            for c in range(self.num_cols):
                t, (ox, oy) = self._tiles[r][c], self.origin(r, c)
                out["count"][r, c] = len(t.spawns)
                for i, (s, g) in enumerate(zip(t.spawns, t.goals)):
                    out["spawn_pos"][r, c, i] = (s.position[0] + ox, s.position[1] + oy, s.position[2])
                    out["spawn_yaw"][r, c, i] = s.yaw
                    out["goal_pos"][r, c, i] = (g.position[0] + ox, g.position[1] + oy, g.position[2])
                    out["goal_heading"][r, c, i] = g.heading
                    out["goal_time"][r, c, i] = g.time
        return out

    def sample_tasks(self, rows: np.ndarray, cols: np.ndarray, rng: np.random.Generator,
                     lanes: np.ndarray | None = None) -> TaskSample:
        """For each robot, one of its tile's spawn/goal pairs, uniformly (or pair `lanes` modulo the tile's count)."""
        rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
        if rows.shape != cols.shape:
            raise ValueError(f"rows {rows.shape} and cols {cols.shape} differ in shape")
        if rows.size and (rows.min() < 0 or rows.max() >= self.num_rows or cols.min() < 0
                          or cols.max() >= self.num_cols):
            raise IndexError(f"rows/cols outside the {self.num_rows} x {self.num_cols} grid")
        t = self._tasks
        count = t["count"][rows, cols]
        if lanes is not None:
            k = np.asarray(lanes, np.int64) % count
        else:
            k = np.minimum((rng.random(rows.shape) * count).astype(np.int64), count - 1)
        idx = (rows, cols, k)
        return TaskSample(spawn_pos=t["spawn_pos"][idx], spawn_yaw=t["spawn_yaw"][idx], goal_pos=t["goal_pos"][idx],
                          goal_heading=t["goal_heading"][idx], goal_time=t["goal_time"][idx])

    # --- geometry -------------------------------------------------------------------------------------------------
    def border_boxes(self) -> list[Box]:
        """Four flat slabs around the grid, top at z = 0, as deep as the hfield's base."""
        b = self.cfg.border
        if b <= 0:
            return []
        lx, ly = self.extent
        bottom = float(self.hfield.min()) - self.cfg.hfield_base
        hz, cz = -bottom / 2, bottom / 2
        return [Box((lx / 2, -b / 2, cz), (lx / 2 + b, b / 2, hz)), Box((lx / 2, ly + b / 2, cz), (lx / 2 + b, b / 2, hz)),
                Box((-b / 2, ly / 2, cz), (b / 2, ly / 2, hz)), Box((lx + b / 2, ly / 2, cz), (b / 2, ly / 2, hz))]

    def add_to(self, spec: mujoco.MjSpec) -> None:
        """Add the world to a spec: one hfield asset + geom `terrain_hfield`, boxes `terrain_box_<k>`, border
        `terrain_border_<k>`. Terrain geoms are contype 0 / conaffinity 1: robots collide with them, they with
        nothing."""
        import mujoco

        lo, hi = float(self.hfield.min()), float(self.hfield.max())
        span = hi - lo if hi > lo else 1.0
        nx, ny = self.hfield.shape
        hf = spec.add_hfield(name="terrain", nrow=ny, ncol=nx,
                             size=[self.extent[0] / 2, self.extent[1] / 2, span, self.cfg.hfield_base])
        hf.userdata = ((self.hfield - lo) / span).T.ravel()  # MuJoCo rows run along y
        spec.worldbody.add_geom(name="terrain_hfield", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain",
                                pos=[self.extent[0] / 2, self.extent[1] / 2, lo], contype=0, conaffinity=1,
                                rgba=TERRAIN_RGBA)
        for prefix, boxes, rgba in (("terrain_box", self.boxes, BOX_RGBA),
                                    ("terrain_border", self.border_boxes(), TERRAIN_RGBA)):
            for k, b in enumerate(boxes):
                spec.worldbody.add_geom(name=f"{prefix}_{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(b.half),
                                        pos=list(b.center), quat=[np.cos(b.yaw / 2), 0.0, 0.0, np.sin(b.yaw / 2)],
                                        contype=0, conaffinity=1, rgba=rgba)

    @functools.cached_property
    def mesh(self) -> trimesh.Trimesh:
        """Whole-world triangle mesh in the world frame: hfield cells split like MuJoCo's (exactly flat 0.4 m blocks
        merged into 2 triangles), boxes and border."""
        import trimesh

        ground = heightfield_mesh(self.hfield, 0.0, 0.0, RESOLUTION, block=MESH_FLAT_BLOCK)
        extra = boxes_mesh(self.boxes + self.border_boxes())
        if extra is None:
            return ground
        vertices = np.concatenate([ground.vertices, extra.vertices])
        faces = np.concatenate([ground.faces, extra.faces + len(ground.vertices)])
        return trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)
