"""Scanned terrains: a triangle mesh (.ply/.obj/.stl, via trimesh) turned into a Tile MuJoCo collides with correctly.

MuJoCo collides with a mesh geom as its convex hull, so a scan cannot be handed over as a mesh. Instead, downward
rays on the tile grid (Embree) take the scan's 2.5-D surface into the height field; where a ray finds free space of at
least `min_clearance` under a ceiling (an overhang: a slab on pillars, a collapsed roof), the hfield takes the ground
below and the overhang becomes boxes (cells merged into rectangles). Then the scan is centred, its ground set to z = 0,
its edges faded to 0 so tiles join, and spawns/goals are put on the flattest patches of the start and goal strips.

`scan` terrain:

| parameter | difficulty 0 | difficulty 1 | note                                                                  |
|-----------|--------------|--------------|-----------------------------------------------------------------------|
| relief    | 0.5          | 1.0          | heights (and boxes) scaled about the ground                           |
| source    | `path`       | `path`       | a mesh file; without one, the scan family's training part (scanset.py) |

`scan_test` terrain (unseen): the held-out test part of the scan family, through the same import path; no test mesh
is ever a `scan` mesh. `rubble` terrain: the rubble mesh of terrains/rubble.py at that difficulty.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field

from terrains.base import Range, TerrainConfig, check_difficulty, finish, lerp
from terrains.mesh import top_surface_raster
from terrains.orient import find_up, ground_incline
from terrains.rubble import RubbleConfig, rubble_mesh
from terrains.scanset import Part, ScanFamilyConfig, draw
from terrains.shapes import Canvas
from terrains.tile import RESOLUTION, TILE_SIZE, Box, Tile
from terrains.walk import WalkConfig

if TYPE_CHECKING:
    import trimesh

UpAxis = Literal["x", "y", "z", "-x", "-y", "-z"]
MIN_OVERHANG_WIDTH = 0.3  # m: a cavity narrower than this (under rubble) stays solid
_FACING_UP_COS = float(np.cos(np.radians(80)))  # a face within 80 degrees of up faces up
_WALK = WalkConfig()
# the steepest ground of the catalogue the robot stands on: walk's stairs at difficulty 1 (rise over tread)
MAX_GROUND_INCLINE = float(max(_WALK.slope_range[1], np.arctan(_WALK.step_height_range[1] / _WALK.step_depth)))
# `--up` -> the rotation taking that axis to +z about the horizontal axis (up x z; a half turn about x for -z), so
# the file's other axes keep their directions: a Y-up export's (x, z, -y) comes back as (x, y, z), not spun about z
_AXES = {"z": np.eye(3), "-z": np.diag([1.0, -1.0, -1.0]),
         "y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]), "-y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
         "x": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]), "-x": np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])}


class ScanError(ValueError):
    """A mesh file that cannot become a terrain; the message is one line naming the file."""


class ScanConfig(TerrainConfig):
    path: str | None = None  # mesh file; relative paths are resolved by the catalogue against the spec's folder
    scale: float = Field(1.0, gt=0)  # file units -> metres (0.001 for mm)
    up: UpAxis = "z"
    relief_range: Range = (0.5, 1.0)
    min_clearance: float = Field(0.35, gt=0)  # free space under a ceiling that makes it an overhang (boxes)
    edge_taper: float = Field(0.3, ge=0)  # m over which heights fade to 0 at the tile edge
    max_boxes: int = Field(256, ge=0)
    strip: float = Field(1.6, gt=0)  # spawn / goal search strip length in x, from the tile edge + 0.4 m
    family: ScanFamilyConfig = Field(ScanFamilyConfig(), description="The meshes used when `path` is None: the "
                                     "scan family, its training part for `scan`, its test part for `scan_test`.")


class ScanTestConfig(ScanConfig):
    path: None = Field(None, description="Always None: scan_test is the scan family's held-out part, not a file.")


class RubbleTerrainConfig(ScanConfig):
    relief_range: Range = (1.0, 1.0)  # difficulty already shapes the rubble
    rubble: RubbleConfig = Field(RubbleConfig(), description="The rubble mesh of the `rubble` terrain.")


def read_mesh(path: str | Path) -> trimesh.Trimesh:
    """Read a mesh file as it is (its own frame and units); any problem is a one-line ScanError naming the file."""
    import trimesh

    path = Path(path)
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ScanError(f"{path}: cannot read mesh ({reason})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ScanError(f"{path}: empty mesh (no triangles)")
    bad = int((~np.isfinite(mesh.vertices)).any(axis=1).sum())
    if bad:
        raise ScanError(f"{path}: degenerate mesh ({bad} of {len(mesh.vertices)} vertices are NaN or infinite)")
    return mesh.copy()


def load_mesh(path: str | Path, scale: float = 1.0, up: str = "z") -> trimesh.Trimesh:
    """Read, validate, orient (up -> +z) and scale a mesh file; any problem is a one-line ScanError naming the file."""
    path = Path(path)
    if up not in _AXES:
        raise ScanError(f"{path}: up axis must be one of {sorted(_AXES)}, got {up!r}")
    return _oriented(read_mesh(path), scale, up, path)


def _oriented(mesh: trimesh.Trimesh, scale: float, up: str, path: Path) -> trimesh.Trimesh:
    mesh = mesh.copy()
    turn = np.eye(4)
    turn[:3, :3] = _AXES[up]
    mesh.apply_transform(turn)
    mesh.apply_scale(scale)
    extent = mesh.bounds[1] - mesh.bounds[0]
    if mesh.area < 1e-6 or min(extent[0], extent[1]) < 2 * RESOLUTION:
        raise ScanError(f"{path}: degenerate mesh (zero area or footprint {extent[0]:.3g} x {extent[1]:.3g} m "
                        f"after scale {scale} and up={up!r})")
    return mesh


def check_mesh(path: str | Path, scale: float = 1.0, up: str = "z", force: bool = False) -> str:
    """What `add-terrain` checks before a mesh becomes a terrain, beyond `load_mesh`: the up axis its geometry shows
    (`--force` keeps a disagreeing `--up`), some face facing up, ground no steeper than the steepest terrain the
    robot stands on. A one-line ScanError naming the file, or the note saying which axis was taken as up and why."""
    path = Path(path)
    if up not in _AXES:
        raise ScanError(f"{path}: up axis must be one of {sorted(_AXES)}, got {up!r}")
    raw = read_mesh(path)
    found = find_up(raw.vertices, raw.faces)
    if not force and not found.agrees(up):
        raise ScanError(f"{path}: {found.refusal(up)}")
    mesh = _oriented(raw, scale, up, path)
    if not np.any(np.abs(mesh.face_normals[:, 2]) >= _FACING_UP_COS):
        raise ScanError(f"{path}: no face facing up with --up {up} (every face is within "
                        f"{90 - np.degrees(np.arccos(_FACING_UP_COS)):.0f} degrees of vertical)")
    lo, hi = mesh.bounds
    mesh.apply_translation((-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, 0.0))
    xs = np.arange(-TILE_SIZE / 2, TILE_SIZE / 2 + 1e-9, 0.1)
    top = _raycast(mesh, xs, np.inf)[0]
    if not np.isfinite(top).any():
        raise ScanError(f"{path}: degenerate mesh (no upward-facing surface under the tile grid)")
    incline = ground_incline(top, xs)
    if incline > MAX_GROUND_INCLINE:
        raise ScanError(f"{path}: its ground is inclined {np.degrees(incline):.0f} degrees with --up {up}, steeper "
                        f"than any terrain the robot stands on ({np.degrees(MAX_GROUND_INCLINE):.0f} degrees, walk's "
                        "steepest stairs)")
    return found.note(up, forced=not found.agrees(up))


def _opening(mask: np.ndarray, w: int) -> np.ndarray:
    """Morphological opening with a w x w square: free space narrower than w cells is not worth a box."""
    from numpy.lib.stride_tricks import sliding_window_view as windows

    lo, hi = w // 2, w - 1 - w // 2
    eroded = windows(np.pad(mask, ((lo, hi), (lo, hi))), (w, w)).all(axis=(2, 3))
    return windows(np.pad(eroded, ((hi, lo), (hi, lo))), (w, w)).any(axis=(2, 3)) & mask


def _raycast(mesh: trimesh.Trimesh, xs: np.ndarray, min_clearance: float):
    """Per grid point: top hit z (NaN on a miss), and for overhangs the ceiling z and the ground z below it."""
    n = len(xs)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    z0 = mesh.bounds[1][2] + 1.0
    origins = np.stack([gx.ravel(), gy.ravel(), np.full(n * n, z0)], 1)
    dirs = np.tile([0.0, 0.0, -1.0], (n * n, 1))
    loc, ray, tri = mesh.ray.intersects_location(origins, dirs, multiple_hits=True)
    top = np.full(n * n, np.nan)
    ceiling, ground = np.full(n * n, np.nan), np.full(n * n, np.nan)
    if len(ray):
        order = np.lexsort((-loc[:, 2], ray))  # by ray, then top to bottom
        ray, z, nz = ray[order], loc[order, 2], mesh.face_normals[tri[order], 2]
        first = np.unique(ray, return_index=True)[1]
        top[ray[first]] = z[first]
        if np.median(nz[first]) < 0:  # scans often come with inverted winding
            nz = -nz
        same = ray[:-1] == ray[1:]
        gap = same & (nz[:-1] < 0) & (nz[1:] > 0) & (z[:-1] - z[1:] >= min_clearance)
        k = np.flatnonzero(gap)
        if len(k):
            k = k[np.unique(ray[k], return_index=True)[1]]  # the highest gap of each ray
            ceiling[ray[k]], ground[ray[k]] = z[k], z[k + 1]
    return top.reshape(n, n), ceiling.reshape(n, n), ground.reshape(n, n)


def _merge_boxes(slab_bottom: np.ndarray, slab_top: np.ndarray, xs: np.ndarray, res: float) -> list[Box]:
    """Greedy rectangles over cells with the same (quantised) slab bottom and top."""
    boxes = []
    used = ~np.isfinite(slab_bottom)
    n = len(xs)
    for i in range(n):
        for j in range(n):
            if used[i, j]:
                continue
            key = (slab_bottom[i, j], slab_top[i, j])
            j1 = j
            while j1 + 1 < n and not used[i, j1 + 1] and (slab_bottom[i, j1 + 1], slab_top[i, j1 + 1]) == key:
                j1 += 1
            i1 = i
            while i1 + 1 < n and all(not used[i1 + 1, jj] and (slab_bottom[i1 + 1, jj], slab_top[i1 + 1, jj]) == key
                                     for jj in range(j, j1 + 1)):
                i1 += 1
            used[i:i1 + 1, j:j1 + 1] = True
            lo, hi = key
            boxes.append(Box(center=((xs[i] + xs[i1]) / 2, (xs[j] + xs[j1]) / 2, (lo + hi) / 2),
                             half=((xs[i1] - xs[i] + res) / 2, (xs[j1] - xs[j] + res) / 2, (hi - lo) / 2)))
    return boxes


def _overhang_boxes(top, ceiling, mask, xs, res, max_boxes: int, name: str) -> list[Box]:
    for q in (0.05, 0.1, 0.2, 0.4):  # coarser height steps until the box budget fits
        bottom = np.where(mask, np.floor(ceiling / q) * q, np.nan)  # lower bottom, higher top: conservative
        upper = np.where(mask, np.maximum(np.ceil(top / q) * q, bottom + q), np.nan)
        boxes = _merge_boxes(bottom, upper, xs, res)
        if len(boxes) <= max_boxes:
            return boxes
    raise ScanError(f"{name}: overhangs need {len(boxes)} boxes, more than max_boxes={max_boxes}")


@functools.lru_cache(maxsize=16)
def _cached_raster(path: str, mtime_ns: int, nbytes: int, scale: float, up: str, clearance: float):
    del mtime_ns, nbytes  # cache key only: a changed file is read again
    return _mesh_raster(load_mesh(path, scale, up), clearance, path)


def _mesh_raster(mesh: trimesh.Trimesh, clearance: float, name: str):
    """Ground-normalised (ground, top, ceiling, overhang mask) rasters on the tile grid."""
    mesh = mesh.copy()
    lo, hi = mesh.bounds
    mesh.apply_translation((-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, 0.0))
    xs = -TILE_SIZE / 2 + RESOLUTION * np.arange(int(round(TILE_SIZE / RESOLUTION)) + 1)
    top, ceiling, ground = _raycast(mesh, xs, clearance)
    if not np.any(np.isfinite(top)):
        raise ScanError(f"{name}: degenerate mesh (no upward-facing surface under the tile grid)")
    floor = float(np.nanpercentile(top, 5))  # the scan's ground level becomes z = 0
    top, ceiling, ground = top - floor, ceiling - floor, ground - floor
    top = np.where(np.isfinite(top), top, 0.0)
    mask = _opening(np.isfinite(ceiling), int(round(MIN_OVERHANG_WIDTH / RESOLUTION)))
    return np.where(mask, ground, top), top, ceiling, mask


def mesh_to_tile(raster, name: str, difficulty: float, rng: np.random.Generator, cfg: ScanConfig) -> Tile:
    """Tile from `_mesh_raster` output: relief scaling, edge taper, overhang boxes, spawns/goals on flat patches."""
    ground, top, ceiling, mask = raster
    relief = lerp(cfg.relief_range, difficulty)
    c = Canvas()
    edge = np.minimum(c.size / 2 - np.abs(c.X), c.size / 2 - np.abs(c.Y))
    fade = np.clip(edge / cfg.edge_taper, 0.0, 1.0) if cfg.edge_taper > 0 else 1.0
    heights = ground * relief * fade
    boxes = _overhang_boxes(top * relief, ceiling * relief, mask, c.g, c.res, cfg.max_boxes, name)
    surface = top_surface_raster(heights, boxes, c.g[0], c.g[0], c.res)
    spawn_xy = _flattest(c, surface, mask, cfg, -1.0)
    goal_xy = _flattest(c, surface, mask, cfg, 1.0)
    return finish(name, difficulty, heights, boxes, cfg, rng, spawn_xy=spawn_xy, goal_xy=goal_xy, extra_time=2.0)


def _window(a: np.ndarray, wx: int, wy: int, reduce) -> np.ndarray:
    """Separable max/min over a (2wx+1) x (2wy+1) window, edges padded with edge values."""
    from numpy.lib.stride_tricks import sliding_window_view as windows

    a = reduce(windows(np.pad(a, ((wx, wx), (0, 0)), mode="edge"), 2 * wx + 1, axis=0), axis=-1)
    return reduce(windows(np.pad(a, ((0, 0), (wy, wy)), mode="edge"), 2 * wy + 1, axis=1), axis=-1)


def _flattest(c: Canvas, surface: np.ndarray, overhang: np.ndarray, cfg: ScanConfig, side: float):
    """Per lane, the point of the start (side -1) or goal (+1) strip whose 0.6 x 0.4 m footprint is flattest."""
    wx, wy = int(round(0.3 / c.res)), int(round(0.2 / c.res))
    rough = _window(surface, wx, wy, np.max) - _window(surface, wx, wy, np.min)
    rough = rough + 10.0 * _window(overhang.astype(float), wx, wy, np.max)
    edge_x = side * (c.size / 2 - 0.4)
    x_lo, x_hi = sorted((edge_x, edge_x - side * cfg.strip))
    points = []
    for y in cfg.lanes:
        nominal = cfg.spawn_x if side < 0 else cfg.goal_x
        cand = c.rect(x_lo, x_hi, y - 0.6, y + 0.6)
        score = np.where(cand, rough + 0.01 * np.hypot(c.X - nominal, c.Y - y), np.inf)  # ties: nearest nominal
        i, j = np.unravel_index(np.argmin(score), score.shape)
        points.append((float(c.X[i, j]), float(c.Y[i, j])))
    return points


def load_scan(path: str | Path, scale: float = 1.0, up: str = "z", difficulty: float = 1.0,
              rng: np.random.Generator | None = None, cfg: ScanConfig | None = None) -> Tile:
    """A mesh file as a Tile (spawn yaw / goal heading drawn from rng, default seed 0)."""
    d = check_difficulty(difficulty)
    cfg = (cfg or ScanConfig()).model_copy(update={"path": str(path), "scale": scale, "up": up})
    return scan(d, rng if rng is not None else np.random.default_rng(0), cfg)


def scan(difficulty: float, rng: np.random.Generator, cfg: ScanConfig | None = None, name: str = "scan") -> Tile:
    d = check_difficulty(difficulty)
    cfg = cfg or ScanConfig()
    if cfg.path is None:
        return _family_tile("train", d, rng, cfg, name)
    p = Path(cfg.path)
    try:
        st = p.stat()
    except OSError as exc:
        raise ScanError(f"{p}: cannot read mesh ({exc.strerror})") from None
    raster = _cached_raster(str(p), st.st_mtime_ns, st.st_size, cfg.scale, cfg.up, cfg.min_clearance)
    return mesh_to_tile(raster, name, d, rng, cfg)


def scan_test(difficulty: float, rng: np.random.Generator, cfg: ScanTestConfig | None = None) -> Tile:
    """The held-out scans: a mesh of the scan family's test part (odd seeds), never one `scan` trains on."""
    return _family_tile("test", check_difficulty(difficulty), rng, cfg or ScanTestConfig(), "scan_test")


def _family_tile(part: Part, d: float, rng: np.random.Generator, cfg: ScanConfig, name: str) -> Tile:
    _, _, mesh = draw(part, d, rng, cfg.family)
    return mesh_to_tile(_mesh_raster(mesh, cfg.min_clearance, name), name, d, rng, cfg)


def rubble(difficulty: float, rng: np.random.Generator, cfg: RubbleTerrainConfig | None = None) -> Tile:
    cfg = cfg or RubbleTerrainConfig()
    if cfg.path is not None:
        return scan(difficulty, rng, cfg, name="rubble")
    d = check_difficulty(difficulty)
    return mesh_to_tile(_mesh_raster(rubble_mesh(d, rng, cfg.rubble), cfg.min_clearance, "rubble"), "rubble", d, rng,
                        cfg)
