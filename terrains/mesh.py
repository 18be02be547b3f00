"""Derived geometry of a Tile: the ray-casting triangle mesh and the top-surface raster.

Both come from the Tile's two fields (height samples + boxes), the same ones MuJoCo gets, so they cannot drift from
the collision model. MuJoCo splits each height-field cell along the diagonal from (x_i, y_j) to (x_i+1, y_j+1)
(checked with mj_ray, and by tests/test_terrains.py); the mesh and the point lookup use that same diagonal, so they are
exact on the hfield, not an approximation of it. trimesh is imported lazily (it costs ~0.8 s).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from terrains.tile import Box, Tile

if TYPE_CHECKING:
    import trimesh


def cell_faces(i: np.ndarray, j: np.ndarray, ny: int) -> np.ndarray:
    """2 triangles for each cell (i, j) of a grid stored x-major (vertex index = i*ny + j), upward normals, split
    like MuJoCo along the diagonal (i, j)-(i+1, j+1): all first triangles, then all second ones."""
    v00 = (np.asarray(i, np.int64) * ny + np.asarray(j, np.int64)).ravel()
    v10, v01 = v00 + ny, v00 + 1
    v11 = v10 + 1
    return np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])


def heightfield_faces(nx: int, ny: int) -> np.ndarray:
    """(2*(nx-1)*(ny-1), 3) vertex indices triangulating every cell of an nx-by-ny grid."""
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    return cell_faces(i, j, ny)


def flat_block_faces(heights: np.ndarray, block: int) -> tuple[np.ndarray, np.ndarray]:
    """Faces for a simplified triangulation: each block x block group of cells that is exactly flat becomes 2
    triangles; every other cell keeps its 2 (MuJoCo's split). Flat blocks meet detailed cells in T-junctions whose
    extra vertices lie exactly on the flat block's edge (same height), so the surface stays closed. Returns
    (faces, detailed-cell mask)."""
    nx, ny = heights.shape
    h = heights
    cell_flat = (h[:-1, :-1] == h[1:, :-1]) & (h[:-1, :-1] == h[:-1, 1:]) & (h[:-1, :-1] == h[1:, 1:])
    bx, by = (nx - 1) // block, (ny - 1) // block
    flat = cell_flat[: bx * block, : by * block].reshape(bx, block, by, block).all(axis=(1, 3))
    detailed = np.ones((nx - 1, ny - 1), bool)
    detailed[: bx * block, : by * block] = ~np.repeat(np.repeat(flat, block, 0), block, 1)
    bi, bj = np.nonzero(flat)
    v00 = (bi * block) * ny + bj * block
    v10, v01 = v00 + block * ny, v00 + block
    v11 = v10 + block
    big = np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])
    return big.astype(np.int64), detailed


def heightfield_mesh(heights: np.ndarray, x0: float, y0: float, resolution: float,
                     block: int = 0) -> trimesh.Trimesh:
    """Triangulated height samples; heights[i, j] sits at (x0 + i*res, y0 + j*res). With block > 1, exactly flat
    block x block patches are merged into 2 triangles each (same surface, far fewer triangles for Embree)."""
    import trimesh

    nx, ny = heights.shape
    gx, gy = np.meshgrid(x0 + resolution * np.arange(nx), y0 + resolution * np.arange(ny), indexing="ij")
    vertices = np.stack([gx.ravel(), gy.ravel(), heights.ravel()], 1)
    if block > 1:
        big, detailed = flat_block_faces(heights, block)
        faces = np.concatenate([cell_faces(*np.nonzero(detailed), ny), big])
    else:
        faces = heightfield_faces(nx, ny)
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)


def box_transform(box: Box, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    c, s = np.cos(box.yaw), np.sin(box.yaw)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    t[:3, 3] = (box.center[0] + offset[0], box.center[1] + offset[1], box.center[2])
    return t


def boxes_mesh(boxes: list[Box], offset: tuple[float, float] = (0.0, 0.0)) -> trimesh.Trimesh | None:
    """Closed box meshes (12 triangles each), or None when there are no boxes."""
    import trimesh

    if not boxes:
        return None
    parts = [trimesh.creation.box(extents=2 * np.asarray(b.half), transform=box_transform(b, offset)) for b in boxes]
    return trimesh.util.concatenate(parts)


def tile_mesh(tile: Tile) -> trimesh.Trimesh:
    """The tile's ray-casting mesh in the tile-local frame: height field (2 triangles per cell) plus closed boxes."""
    import trimesh

    x0 = tile.grid[0]
    parts = [heightfield_mesh(tile.heights, x0, x0, tile.resolution)]
    box_part = boxes_mesh(tile.boxes)
    if box_part is not None:
        parts.append(box_part)
    return trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]


def _inside_box(box: Box, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    c, s = np.cos(box.yaw), np.sin(box.yaw)
    dx, dy = x - box.center[0], y - box.center[1]
    u, v = c * dx + s * dy, -s * dx + c * dy  # into the box frame
    return (np.abs(u) <= box.half[0]) & (np.abs(v) <= box.half[1])


def hfield_at(heights: np.ndarray, x0: float, y0: float, resolution: float, xy: np.ndarray) -> np.ndarray:
    """Piecewise-linear height on MuJoCo's triangles at points xy (..., 2); points outside are clamped to the edge."""
    nx, ny = heights.shape
    fx = np.clip((xy[..., 0] - x0) / resolution, 0.0, nx - 1.0)
    fy = np.clip((xy[..., 1] - y0) / resolution, 0.0, ny - 1.0)
    i = np.minimum(fx.astype(np.int64), nx - 2)
    j = np.minimum(fy.astype(np.int64), ny - 2)
    u, v = fx - i, fy - j
    h00, h10 = heights[i, j], heights[i + 1, j]
    h01, h11 = heights[i, j + 1], heights[i + 1, j + 1]
    lower = u >= v  # triangle (00, 10, 11) below the diagonal, else (00, 11, 01)
    return np.where(lower, h00 + u * (h10 - h00) + v * (h11 - h10), h00 + v * (h01 - h00) + u * (h11 - h01))


def surface_at(heights: np.ndarray, boxes: list[Box], xy: np.ndarray, size: float, resolution: float) -> np.ndarray:
    """Top surface (what a downward ray from high above hits) at tile-local points xy (..., 2)."""
    xy = np.asarray(xy, float)
    z = hfield_at(heights, -size / 2, -size / 2, resolution, xy)
    for b in boxes:
        z = np.where(_inside_box(b, xy[..., 0], xy[..., 1]), np.maximum(z, b.top), z)
    return z


# An elevation map holds one height per cell. Under an overhang (a table top) it holds the ground the robot walks on,
# as ANYmal's elevation mapping does when it drops the points above the robot; the depth cameras and the critic's
# scan still see the overhang. A box whose underside is this far above the ground below it is an overhang.
OVERHANG_CLEARANCE = 0.3  # m


def top_surface_raster(heights: np.ndarray, boxes: list[Box], x0: float, y0: float, resolution: float,
                       overhangs: bool = False) -> np.ndarray:
    """heights with box tops stamped in, sampled on the same grid (x0 + i*res, y0 + j*res). Overhangs (boxes
    `OVERHANG_CLEARANCE` or more above the ground under them) are left out unless `overhangs`."""
    top = heights.copy()
    if not boxes:
        return top
    nx, ny = heights.shape
    gx = x0 + resolution * np.arange(nx)
    gy = y0 + resolution * np.arange(ny)
    for b in boxes:
        r = float(np.hypot(b.half[0], b.half[1]))  # bounding window of the rotated footprint
        ia, ib = np.searchsorted(gx, b.center[0] - r), np.searchsorted(gx, b.center[0] + r, side="right")
        ja, jb = np.searchsorted(gy, b.center[1] - r), np.searchsorted(gy, b.center[1] + r, side="right")
        if ia >= ib or ja >= jb:
            continue
        wx, wy = np.meshgrid(gx[ia:ib], gy[ja:jb], indexing="ij")
        inside = _inside_box(b, wx, wy)
        if not overhangs and inside.any() and b.bottom - heights[ia:ib, ja:jb][inside].max() >= OVERHANG_CLEARANCE:
            continue
        window = top[ia:ib, ja:jb]
        window[:] = np.where(inside, np.maximum(window, b.top), window)
    return top


def top_surface(tile: Tile, overhangs: bool = False) -> np.ndarray:
    """Height raster on the tile's grid including box tops (overhangs only if asked); what elevation maps sample."""
    x0 = tile.grid[0]
    return top_surface_raster(tile.heights, tile.boxes, x0, x0, tile.resolution, overhangs)


_UNITS = ((100.0, "millimetres", 0.001), (10.0, "centimetres", 0.01))  # span in tiles above which, unit, --scale


def mesh_checks(vertices: np.ndarray, scale: float, up: str, tile_size: float,
                extent_up: bool = True) -> tuple[list[str], list[str]]:
    """What a scan's extent says before it becomes a terrain: (problems that refuse it, hints). `vertices` are the
    file's, before `--up`/`--scale`. Hints name the `--scale` or `--up` that would fit: a span of hundreds of tiles
    reads as centimetres or millimetres, an "up" extent far above the thinnest one (with `extent_up`: where the
    face normals do not tell the up axis, terrains/orient.py) as a Y-up export; a scan larger than a tile is cropped
    to its centre."""
    axes = "xyz"
    if not np.isfinite(scale) or scale <= 0:
        return [f"--scale must be > 0 (mesh units to metres), got {scale:g}"], []
    v = np.asarray(vertices, float)
    if v.ndim != 2 or len(v) < 3 or not np.isfinite(v).all():
        return ["degenerate mesh: fewer than 3 finite vertices"], []
    extent = (v.max(0) - v.min(0)) * scale
    k = axes.index(up.lstrip("-"))
    height, footprint = extent[k], np.delete(extent, k)
    if np.sort(extent)[1] <= 0:
        return [f"degenerate mesh: extent {' x '.join(f'{e:.3g}' for e in extent)} m (flat in two axes)"], []
    hints = []
    flattest = axes[int(np.argmin(extent))]
    if extent_up and flattest != up.lstrip("-") and height > 4 * extent.min():
        hints.append(f"with --up {up} the mesh stands {height:.3g} m tall on a {footprint[0]:.3g} x "
                     f"{footprint[1]:.3g} m footprint: its up axis looks like {flattest} (--up {flattest})")
    span = footprint.max()
    unit = next(((u, fix) for factor, u, fix in _UNITS if span > factor * tile_size), None)
    if unit:
        hints.append(f"the mesh spans {span:.4g} m at --scale {scale:g} ({span / tile_size:.0f} tiles of "
                     f"{tile_size:g} m): in {unit[0]}? (--scale {scale * unit[1]:g})")
    if span > tile_size:
        hints.append(f"the mesh spans {footprint[0]:.3g} x {footprint[1]:.3g} m and a tile {tile_size:g} m: only its "
                     f"central {tile_size:g} x {tile_size:g} m become the terrain")
    elif span < tile_size / 8:
        hints.append(f"the mesh spans only {footprint[0]:.3g} x {footprint[1]:.3g} m of a {tile_size:g} m tile "
                     f"(metres expected: is --scale {scale:g} right?)")
    return [], hints
