"""Which way is up in a scan, read from its geometry rather than guessed from its extent.

A ground scan has most of its area facing one way, against gravity: the axis along which the largest share of the
area-weighted face normals points is the up axis. Which end of that axis is up comes from two cues. Its relief:
seen from above, a ground scan shows its rubble, slabs and steps; seen from below, the flat underside of its ground
(winding-independent, so it holds for scans whose faces are wound inward). Failing that, its winding: an open
ground sheet wound outwards has its vector area (sum of area-weighted normals) pointing up. A mesh that shows
neither (a closed, symmetric body) leaves the sign of `--up` as given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

AXES = "xyz"
FACING_COS = float(np.cos(np.pi / 4))  # a face counts towards an axis when its normal is within 45 degrees of it
DECISIVE = 1.5  # the up axis's area share must be this many times the next axis's
MIN_SHARE = 0.3  # ... and at least this share of the whole area
RELIEF_RATIO = 1.5  # the side with this many times the other's relief is the top
COHERENT = 0.15  # |vector area| / unsigned area along the axis above which the winding says which end is up
_RELIEF_SAMPLES = 48  # rays per side of the footprint for the relief cue


@dataclass(frozen=True)
class Orientation:
    """What a mesh's geometry says about its up axis (in the file's frame)."""

    axis: int | None  # 0, 1, 2 for x, y, z; None when the normals do not single one out
    sign: int  # +1 / -1 when relief or winding tells which end is up, 0 when neither does
    shares: tuple[float, float, float]  # share of the area facing along x, y, z
    cue: str  # how the sign was found ("relief", "winding", "")

    @property
    def up(self) -> str | None:
        """The `--up` value the mesh shows (`-y` for a scan upside down along y), None when it does not tell."""
        if self.axis is None:
            return None
        return ("-" if self.sign < 0 else "") + AXES[self.axis]

    def agrees(self, up: str) -> bool:
        """Whether `--up up` fits what the mesh shows (an axis it does not single out, or a sign it does not tell,
        fits any)."""
        if self.axis is None:
            return True
        if up.lstrip("-") != AXES[self.axis]:
            return False
        return self.sign == 0 or (self.sign < 0) == up.startswith("-")

    def reason(self) -> str:
        shares = ", ".join(f"{a} {s:.0%}" for a, s in zip(AXES, self.shares))
        if self.axis is None:
            return f"no axis has most of its area facing along it (area-weighted normals: {shares})"
        a = AXES[self.axis]
        why = {"relief": f"its relief rises towards {'-' if self.sign < 0 else '+'}{a}",
               "winding": f"its faces point to {'-' if self.sign < 0 else '+'}{a}",
               "": f"which end of {a} is up it does not tell"}[self.cue]
        return f"{self.shares[self.axis]:.0%} of its area faces along {a} (area-weighted normals: {shares}); {why}"

    def refusal(self, up: str) -> str:
        return f"with --up {up} it stands the wrong way: {self.reason()}: pass --up {self.up} (--force keeps --up {up})"

    def note(self, up: str, forced: bool = False) -> str:
        """Which axis was taken as up and why (the preview's and add-terrain's line)."""
        if self.agrees(up):
            suffix = "" if self.axis is not None else "; --up as given"
            return f"up axis {up}: {self.reason()}{suffix}"
        return f"up axis {up} (--force; the mesh shows {self.up}: {self.reason()})"


def facing_shares(normals: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """Share of the total area whose normal is within 45 degrees of each axis (either direction)."""
    total = float(areas.sum())
    if total <= 0:
        return np.zeros(3)
    return np.array([areas[np.abs(normals[:, k]) >= FACING_COS].sum() / total for k in range(3)])


def _relief(vertices: np.ndarray, faces: np.ndarray, axis: int) -> tuple[float, float]:
    """Spread (std) of the surface seen from the + end of `axis` and from the - end, on a grid over the footprint."""
    import trimesh

    order = [(axis + 1) % 3, (axis + 2) % 3, axis]  # a cyclic permutation: `axis` becomes z, no mirror
    mesh = trimesh.Trimesh(vertices[:, order], faces, process=False, validate=False)
    lo, hi = mesh.bounds
    n = _RELIEF_SAMPLES
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n + 2)[1:-1], np.linspace(lo[1], hi[1], n + 2)[1:-1])
    spread = []
    for z0, dz in ((hi[2] + 1.0, -1.0), (lo[2] - 1.0, 1.0)):
        origins = np.stack([gx.ravel(), gy.ravel(), np.full(n * n, z0)], 1)
        loc, _, _ = mesh.ray.intersects_location(origins, np.tile([0.0, 0.0, dz], (n * n, 1)), multiple_hits=False)
        spread.append(float(np.std(loc[:, 2])) if len(loc) > 1 else 0.0)
    return spread[0], spread[1]


def find_up(vertices: np.ndarray, faces: np.ndarray) -> Orientation:
    """The up axis a mesh shows (file frame): the axis most of its area faces along, its sign from relief or
    winding."""
    v, f = np.asarray(vertices, float), np.asarray(faces, np.int64)
    cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # 2 x area x unit normal
    areas = np.linalg.norm(cross, axis=1) / 2
    normals = np.divide(cross, 2 * areas[:, None], out=np.zeros_like(cross), where=areas[:, None] > 0)
    shares = facing_shares(normals, areas)
    first, second = np.sort(shares)[::-1][:2]
    rounded = tuple(float(s) for s in shares)
    if first < MIN_SHARE or first < DECISIVE * second:
        return Orientation(None, 0, rounded, "")
    k = int(np.argmax(shares))
    top, bottom = _relief(v, f, k)
    eps = 1e-4 * float(np.ptp(v, axis=0).max())
    if max(top, bottom) > eps and max(top, bottom) >= RELIEF_RATIO * min(top, bottom):
        return Orientation(k, 1 if top > bottom else -1, rounded, "relief")
    vector_area = float(cross[:, k].sum()) / 2
    unsigned = float(np.abs(cross[:, k]).sum()) / 2
    if unsigned > 0 and abs(vector_area) >= COHERENT * unsigned:
        return Orientation(k, 1 if vector_area > 0 else -1, rounded, "winding")
    return Orientation(k, 0, rounded, "")


def ground_incline(top: np.ndarray, xs: np.ndarray) -> float:
    """Incline (rad) of the plane fitted to a top-surface raster `top[i, j]` at (xs[i], xs[j]); NaN cells (rays
    that missed) are left out."""
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    hit = np.isfinite(top)
    if hit.sum() < 3:
        return 0.0
    a = np.stack([gx[hit], gy[hit], np.ones(int(hit.sum()))], 1)
    (sx, sy, _), *_ = np.linalg.lstsq(a, top[hit], rcond=None)
    return float(np.arctan(np.hypot(sx, sy)))
