"""Raster drawing on a tile's height samples: rectangles, ramps, stairs, pits with stones, rocks, rough noise.

Every generator draws on a Canvas, then hands `canvas.h` (and its boxes) to `terrains.base.finish`. Heights are
samples at grid vertices (x = -4 + i*0.05), so a feature drawn over [x0, x1] covers the samples inside it.
"""

from __future__ import annotations

import numpy as np

from terrains.tile import RESOLUTION, TILE_SIZE, Box

INF = float("inf")


class Canvas:
    def __init__(self, size: float = TILE_SIZE, resolution: float = RESOLUTION):
        n = int(round(size / resolution)) + 1
        self.size, self.res = size, resolution
        self.g = -size / 2 + resolution * np.arange(n)
        self.X, self.Y = np.meshgrid(self.g, self.g, indexing="ij")
        self.h = np.zeros((n, n))

    def rect(self, x0: float = -INF, x1: float = INF, y0: float = -INF, y1: float = INF) -> np.ndarray:
        return (self.X >= x0) & (self.X <= x1) & (self.Y >= y0) & (self.Y <= y1)

    def rot_rect(self, cx: float, cy: float, half_x: float, half_y: float, yaw: float) -> np.ndarray:
        c, s = np.cos(yaw), np.sin(yaw)
        dx, dy = self.X - cx, self.Y - cy
        return (np.abs(c * dx + s * dy) <= half_x) & (np.abs(-s * dx + c * dy) <= half_y)

    def segment(self, p0: tuple[float, float], p1: tuple[float, float], half_width: float) -> np.ndarray:
        """Samples within half_width of the segment p0-p1 (a straight beam)."""
        p0a, d = np.asarray(p0), np.asarray(p1) - np.asarray(p0)
        t = np.clip(((self.X - p0a[0]) * d[0] + (self.Y - p0a[1]) * d[1]) / float(d @ d), 0.0, 1.0)
        return np.hypot(self.X - p0a[0] - t * d[0], self.Y - p0a[1] - t * d[1]) <= half_width

    def ramp(self, x0: float, x1: float, z0: float, z1: float) -> None:
        """Linear slope from z0 at x0 to z1 at x1 over the full width."""
        m = self.rect(x0, x1)
        self.h[m] = z0 + (self.X[m] - x0) / (x1 - x0) * (z1 - z0)

    def stairs(self, x0: float, depth: float, rise: float, n: int, z0: float = 0.0) -> float:
        """n steps of `depth` starting at x0, each `rise` higher (negative rise goes down); returns the end x."""
        for k in range(n):
            self.h[self.rect(x0 + k * depth, x0 + (k + 1) * depth)] = z0 + (k + 1) * rise
        return x0 + n * depth

    def rock(self, cx: float, cy: float, cz: float, rx: float, ry: float, rz: float, yaw: float = 0.0) -> None:
        """Raise the ground to the upper half of an ellipsoid (a boulder) where it is higher."""
        r = max(rx, ry)
        ia, ib = np.searchsorted(self.g, cx - r), np.searchsorted(self.g, cx + r, side="right")
        ja, jb = np.searchsorted(self.g, cy - r), np.searchsorted(self.g, cy + r, side="right")
        if ia >= ib or ja >= jb:
            return
        c, s = np.cos(yaw), np.sin(yaw)
        dx, dy = self.X[ia:ib, ja:jb] - cx, self.Y[ia:ib, ja:jb] - cy
        q = 1.0 - ((c * dx + s * dy) / rx) ** 2 - ((-s * dx + c * dy) / ry) ** 2
        top = np.where(q > 0, cz + rz * np.sqrt(np.maximum(q, 0.0)), -INF)
        self.h[ia:ib, ja:jb] = np.maximum(self.h[ia:ib, ja:jb], top)

    def rough(self, amplitude: float, rng: np.random.Generator, cell: float = 0.1, taper: float = 0.3) -> None:
        """Add uniform noise in [-amplitude, amplitude] drawn every `cell` m and interpolated (legged_gym's random
        uniform terrain), faded to zero over `taper` m at the tile edges so neighbouring tiles meet at the same
        height."""
        if amplitude <= 0:
            return
        step = max(1, int(round(cell / self.res)))
        coarse_g = self.g[::step] if (len(self.g) - 1) % step == 0 else np.append(self.g[::step], self.g[-1])
        coarse = rng.uniform(-amplitude, amplitude, size=(len(coarse_g), len(coarse_g)))
        rows = np.stack([np.interp(self.g, coarse_g, coarse[:, k]) for k in range(len(coarse_g))], 1)
        noise = np.stack([np.interp(self.g, coarse_g, rows[k]) for k in range(len(self.g))], 0)
        edge = np.minimum(self.size / 2 - np.abs(self.X), self.size / 2 - np.abs(self.Y))
        self.h += noise * np.clip(edge / taper, 0.0, 1.0)

    def stones(self, region: np.ndarray, x_span: tuple[float, float], stone: float, gap: float, pit: float,
               rng: np.random.Generator, boxes: list[Box], top: float = 0.0, height_jitter: float = 0.0,
               pos_jitter: float = 0.0) -> None:
        """Sink `region` to -pit, then stand square stones (side at least `stone`, spaced by `gap`) on the pit floor
        up to about `top`, appended to `boxes`; none where `region` leaves no pit.

        The rows of stones fill x_span with exactly one `gap` before the first row and after the last: the stones
        widen to take up what is left over (left to the end gaps, it made 0.33 m trenches at difficulty 0 that
        the walk expert fell into). The grid is centred in y; stone heights and positions jitter uniformly.

        Why boxes: a height field has no vertical sides, so a gap of one cell (5 cm) is a V groove 10 cm wide at the
        top, which swallows a 6 cm foot 20 cm deep and holds it (the walk expert got stuck at stepping stones' first
        gap at difficulty 0; the student scored 1.6 % on climb down on stones at 0, 31 % on box stones). Between box
        stones a foot narrower than the gap falls in, a wider one is carried. Box stones start and end at the ground
        samples that bound the pit, so the pit's own one-cell edge ramp is no wider gap.
        """
        self.h[region] = -pit
        inside = self.g[(self.g >= x_span[0]) & (self.g <= x_span[1])]
        x_span = (inside[0] - self.res, inside[-1] + self.res)
        length = x_span[1] - x_span[0]
        nx = max(1, int((length - gap) // (stone + gap)))
        stone = max(stone, (length - (nx + 1) * gap) / nx)
        pitch = stone + gap
        xs = x_span[0] + gap + stone / 2 + pitch * np.arange(nx)
        ny = int(np.ceil(self.size / pitch)) + 1
        ys = pitch * (np.arange(ny) - (ny - 1) / 2)
        half = self.size / 2
        for x in xs:
            for y in ys:
                jx, jy = rng.uniform(-pos_jitter, pos_jitter, 2)
                z = top + rng.uniform(-height_jitter, height_jitter)
                x0, x1, y0, y1 = x + jx - stone / 2, x + jx + stone / 2, y + jy - stone / 2, y + jy + stone / 2
                x0, x1, y0, y1 = max(x0, x_span[0]), min(x1, x_span[1]), max(y0, -half), min(y1, half)
                # clipped to the pit and the tile; none where the region leaves no pit (under a platform)
                if x1 > x0 and y1 > y0 and (region & self.rect(x0, x1, y0, y1)).any():
                    boxes.append(Box(center=(float(x0 + x1) / 2, float(y0 + y1) / 2, float(z - pit) / 2),
                                     half=(float(x1 - x0) / 2, float(y1 - y0) / 2, float(z + pit) / 2)))
