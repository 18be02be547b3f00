"""One static Embree scene of the world mesh, shared by every ray sensor (depth cameras, scan).

Rays go in 16-ray packets through `sim.sensors.packets` where its kernel can be built (~1.9x faster), else through
embreex's `EmbreeScene.run`, which loops `rtcIntersect1`. Both release the GIL, so splitting a batch into one chunk
per thread and running the chunks on a thread pool scales with cores (measured ~1.8x on 2 cores; 2-16 chunks per
thread measured the same on a loaded machine).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import trimesh

from sim.sensors.packets import PacketScene
from sim.sensors.packets import load as load_packets

_MIN_CHUNK = 4096  # below this the thread hand-off costs more than it saves


class RayCaster:
    """Casts batches of rays against one static triangle mesh; distances in metres, `inf` where nothing is hit.

    Vertices are shifted by the mesh centre before the float32 conversion so that a large world keeps millimetre
    precision far from the origin; origins are shifted the same way on every cast. `packets=False` keeps embreex's
    single rays (robust mode: no ray slips through an edge) even where the packet kernel is available.
    """

    def __init__(self, mesh: trimesh.Trimesh, num_threads: int = 2, packets: bool = True) -> None:
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        if vertices.ndim != 2 or vertices.shape[1:] != (3,) or len(faces) == 0:
            raise ValueError(f"RayCaster: mesh needs vertices (V, 3) and >= 1 face, got {vertices.shape} / "
                             f"{faces.shape}")
        if not np.all(np.isfinite(vertices)):
            raise ValueError("RayCaster: mesh vertices contain NaN or inf")
        if faces.min() < 0 or faces.max() >= len(vertices):
            raise ValueError("RayCaster: mesh faces index outside the vertex array")
        self.offset = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        self.num_triangles = len(faces)
        self.num_threads = max(1, int(num_threads))
        kernel = load_packets() if packets else None
        self._packets = PacketScene(kernel, vertices - self.offset, faces) if kernel is not None else None
        if self._packets is None:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh

            self._scene = rtcore_scene.EmbreeScene()
            # TriangleMesh registers itself with the scene; keep a reference so its buffers live as long as the scene
            self._mesh = TriangleMesh(scene=self._scene, vertices=(vertices - self.offset).astype(np.float32),
                                      indices=faces.astype(np.int32))
        self._pool = ThreadPoolExecutor(self.num_threads) if self.num_threads > 1 else None

    def cast(self, origins: np.ndarray, dirs: np.ndarray, max_dist: np.ndarray | float | None = None) -> np.ndarray:
        """Distances along unit `dirs` from `origins` (both (M, 3)) to the first hit, float32 (M,), inf for no hit.

        `max_dist` (scalar or (M,)) stops the search early; a hit farther than it is reported as inf. Bounding the
        rays is both faster and what a range-limited sensor sees.
        """
        origins = np.asarray(origins)
        dirs = np.asarray(dirs)
        if origins.shape != dirs.shape or origins.ndim != 2 or origins.shape[1] != 3:
            raise ValueError(f"RayCaster.cast: origins and dirs must both be (M, 3), got {origins.shape} / "
                             f"{dirs.shape}")
        return self._run(np.ascontiguousarray(origins - self.offset, dtype=np.float32), dirs, max_dist)

    def cast_bundles(self, origins: np.ndarray, dirs: np.ndarray, max_dist: np.ndarray | float | None = None
                     ) -> np.ndarray:
        """Bundles of rays sharing an origin (a camera): origins (K, 3), dirs (K, P, 3) -> distances (K, P).

        Same as `cast` on the repeated origins; each worker repeats the origins of its own chunk of bundles.
        `max_dist` is a scalar, (P,) (the same bound in every bundle, e.g. a far plane per pixel) or (K, P).
        """
        origins = np.asarray(origins)
        dirs = np.asarray(dirs)
        if origins.ndim != 2 or origins.shape[1] != 3 or dirs.ndim != 3 or dirs.shape[::2] != (len(origins), 3):
            raise ValueError(f"RayCaster.cast_bundles: need origins (K, 3) and dirs (K, P, 3), got {origins.shape} / "
                             f"{dirs.shape}")
        k, p = dirs.shape[:2]
        if max_dist is None:
            tfar = None
            out = np.full((k, p), np.inf, dtype=np.float32)
        else:
            tfar = np.asarray(max_dist, dtype=np.float32)
            tfar = tfar.reshape(k, p) if tfar.ndim == 1 and tfar.size == k * p else tfar
            out = np.array(np.broadcast_to(tfar, (k, p)), dtype=np.float32, order="C")  # tfar in, distances out
        if k == 0 or p == 0:
            return out
        org = np.ascontiguousarray(origins - self.offset, dtype=np.float32)
        dr = np.ascontiguousarray(dirs, dtype=np.float32)

        def run(lo: int, hi: int) -> None:
            if self._packets is not None:
                self._packets.cast(org[lo:hi], dr[lo:hi], out[lo:hi], org_every=p)
                return
            # `dists` is updated in place (a miss keeps its tfar); assigning the result back keeps that an
            # implementation detail of embreex
            out[lo:hi] = self._scene.run(np.repeat(org[lo:hi], p, axis=0), dr[lo:hi].reshape(-1, 3),
                                         dists=out[lo:hi].reshape(-1), query="DISTANCE").reshape(hi - lo, p)

        self._map(run, k, k * p)
        miss = out >= 1e36
        if tfar is not None:
            miss |= out >= tfar
        out[miss] = np.inf
        return out

    def cast_cameras(self, origins: np.ndarray, rot: np.ndarray, dirs: np.ndarray, cam_ids: np.ndarray,
                     max_dist: np.ndarray | float | None = None) -> np.ndarray:
        """Cameras sharing ray patterns: camera k casts dirs[cam_ids[k]] ((C, P, 3), e.g. a mount's rays in the base
        frame) rotated by rot[k] ((K, 3, 3)) from origins[k]; `max_dist` scalar or (P,). -> distances (K, P).

        Same as `cast_bundles` on the rotated directions; with packets the rotation is done ray by ray in the kernel.
        """
        origins, rot, cam_ids = np.asarray(origins), np.asarray(rot), np.asarray(cam_ids, dtype=np.int64)
        k, p = len(origins), dirs.shape[1]
        if self._packets is None:
            world = np.matmul(dirs[cam_ids], rot.astype(np.float32).transpose(0, 2, 1))  # (K, P, 3)
            return self.cast_bundles(origins, world, max_dist)
        bound = np.full(p, np.inf, np.float32) if max_dist is None else \
            np.ascontiguousarray(np.broadcast_to(np.asarray(max_dist, np.float32), (p,)))
        out = np.empty((k, p), dtype=np.float32)
        org = np.ascontiguousarray(origins - self.offset, dtype=np.float32)
        rot32 = np.ascontiguousarray(rot, dtype=np.float32)
        dirs32 = np.ascontiguousarray(dirs, dtype=np.float32)
        cam = np.ascontiguousarray(cam_ids)

        def run(lo: int, hi: int) -> None:
            self._packets.cast_cameras(org[lo:hi], rot32[lo:hi], dirs32, cam[lo:hi], bound, out[lo:hi])

        self._map(run, k, k * p)
        return out

    def _map(self, run: Callable[[int, int], None], n: int, num_rays: int) -> None:
        """run(lo, hi) over [0, n), one chunk per thread when there are rays enough (num_rays in all)."""
        if self._pool is None or num_rays < 2 * _MIN_CHUNK:
            run(0, n)
            return
        chunks = int(min(self.num_threads, n))
        bounds = np.linspace(0, n, chunks + 1).astype(int)
        list(self._pool.map(run, bounds[:-1], bounds[1:]))

    def _run(self, org: np.ndarray, dirs: np.ndarray, max_dist) -> np.ndarray:
        m = len(org)
        if m == 0:
            return np.zeros(0, dtype=np.float32)
        dr = np.ascontiguousarray(dirs, dtype=np.float32)
        if max_dist is None:
            tfar = None
            out = np.full(m, np.inf, dtype=np.float32)
        else:
            tfar = np.broadcast_to(np.asarray(max_dist, dtype=np.float32), (m,))
            out = np.array(tfar, dtype=np.float32)  # a fresh copy: Embree's tfar on input, the distance on output

        def run(lo: int, hi: int) -> None:
            if self._packets is not None:
                self._packets.cast(org[lo:hi], dr[lo:hi], out[lo:hi])
            else:
                out[lo:hi] = self._scene.run(org[lo:hi], dr[lo:hi], dists=out[lo:hi], query="DISTANCE")

        self._map(run, m, m)
        miss = out >= 1e36
        if tfar is not None:
            miss |= out >= tfar
        out[miss] = np.inf
        return out

    @property
    def uses_packets(self) -> bool:
        return self._packets is not None

    def close(self) -> None:
        if self._packets is not None:
            self._packets.close()
        if self._pool is not None:
            self._pool.shutdown(wait=False)
            self._pool = None

    def __del__(self) -> None:  # threads of a dropped caster should not linger
        try:
            self.close()
        except Exception:
            pass
