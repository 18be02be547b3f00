"""Ray casting on Warp's mesh BVH (`wp.Mesh` + `wp.mesh_query_ray`), on the CPU device or a CUDA GPU, as Isaac Lab's
ray caster does: a drop-in for `RayCaster` (`cast`, `cast_cameras`) over the same static world mesh, so depth
cameras, the scan and elevation maps can be computed where the physics runs. Torch tensors on the caster's device
go in and come out without a copy (`wp.from_torch` / `wp.to_torch`); numpy arrays as `RayCaster`'s. Embree stays
the CPU path and the reference these rays are checked against (`parkour sim compare-backends`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
import trimesh

from sim.backend_warp import import_warp

_kernels: dict = {}


def _build_kernels(wp) -> dict:
    if _kernels:
        return _kernels

    @wp.kernel
    def cast(mesh: wp.uint64, org: wp.array(dtype=wp.vec3), dirs: wp.array(dtype=wp.vec3),
             tmax: wp.array(dtype=float), out: wp.array(dtype=float)):
        i = wp.tid()
        q = wp.mesh_query_ray(mesh, org[i], dirs[i], tmax[i])
        out[i] = wp.where(q.result, q.t, wp.inf)

    @wp.kernel
    def cast_cameras(mesh: wp.uint64, org: wp.array(dtype=wp.vec3), rot: wp.array(dtype=wp.mat33),
                     dirs: wp.array2d(dtype=wp.vec3), cam: wp.array(dtype=int), tmax: wp.array(dtype=float),
                     out: wp.array2d(dtype=float)):
        k, p = wp.tid()
        q = wp.mesh_query_ray(mesh, org[k], rot[k] * dirs[cam[k], p], tmax[p])
        out[k, p] = wp.where(q.result, q.t, wp.inf)

    _kernels.update(cast=cast, cast_cameras=cast_cameras)
    return _kernels


class WarpRayCaster:
    """Casts batches of rays against one static triangle mesh on a Warp device; same contract as `RayCaster`:
    distances in metres (float32), `inf` where nothing is hit within `max_dist`. Vertices are centred before the
    float32 conversion, as there."""

    def __init__(self, mesh: trimesh.Trimesh, device: str = "cpu") -> None:
        wp, _ = import_warp()
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        if vertices.ndim != 2 or vertices.shape[1:] != (3,) or len(faces) == 0:
            raise ValueError(f"WarpRayCaster: mesh needs vertices (V, 3) and >= 1 face, got {vertices.shape} / "
                             f"{faces.shape}")
        self._wp, self.device = wp, device
        self._k = _build_kernels(wp)
        self.offset = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        self._offset_t: torch.Tensor | None = None  # the offset on the device of the tensors cast
        self.num_triangles = len(faces)
        self._points = wp.array((vertices - self.offset).astype(np.float32), dtype=wp.vec3, device=device)
        self._faces = wp.array(faces.astype(np.int32).ravel(), dtype=int, device=device)
        self._mesh = wp.Mesh(points=self._points, indices=self._faces)

    def _arr(self, x, dtype):
        """A Warp array of `x` on the caster's device: a torch tensor there is shared, not copied (the GPU path)."""
        if isinstance(x, torch.Tensor):
            if dtype is int:
                return self._wp.from_torch(x.to(torch.int32).contiguous(), dtype=self._wp.int32)
            return self._wp.from_torch(x.to(torch.float32).contiguous(), dtype=self._wp.float32 if dtype is float
                                       else dtype)
        return self._wp.array(np.ascontiguousarray(x, dtype=np.float32 if dtype is not int else np.int32),
                              dtype=dtype, device=self.device)

    def _out(self, out, like):
        """Distances as `like` came: a torch tensor on the device (no copy), else numpy."""
        return self._wp.to_torch(out) if isinstance(like, torch.Tensor) else out.numpy()

    def cast(self, origins: np.ndarray, dirs: np.ndarray, max_dist: np.ndarray | float | None = None) -> np.ndarray:
        """Distances along unit `dirs` from `origins` (both (M, 3)) to the first hit, float32 (M,)."""
        wp = self._wp
        like = origins
        if not isinstance(origins, torch.Tensor):
            origins, dirs = np.asarray(origins), np.asarray(dirs)
        if origins.shape != dirs.shape or origins.ndim != 2 or origins.shape[1] != 3:
            raise ValueError(f"WarpRayCaster.cast: origins and dirs must both be (M, 3), got {origins.shape} / "
                             f"{dirs.shape}")
        m = len(origins)
        if m == 0:
            return self._out(wp.empty(0, dtype=float, device=self.device), like)
        if isinstance(origins, torch.Tensor):  # the bound made on the device, not copied up
            tmax = max_dist if isinstance(max_dist, torch.Tensor) else origins.new_full(
                (m,), np.inf if max_dist is None else float(max_dist), dtype=torch.float32)
        else:
            tmax = np.broadcast_to(np.asarray(np.inf if max_dist is None else max_dist, np.float32), (m,))
        out = wp.empty(m, dtype=float, device=self.device)
        wp.launch(self._k["cast"], dim=m, device=self.device,
                  inputs=[self._mesh.id, self._arr(self._centred(origins), wp.vec3), self._arr(dirs, wp.vec3),
                          self._arr(tmax, float)], outputs=[out])
        return self._out(out, like)

    def cast_cameras(self, origins: np.ndarray, rot: np.ndarray, dirs: np.ndarray, cam_ids: np.ndarray,
                     max_dist: np.ndarray | float | None = None) -> np.ndarray:
        """Camera k casts dirs[cam_ids[k]] ((C, P, 3), base frame) rotated by rot[k] from origins[k]; `max_dist`
        scalar or (P,) -> distances (K, P). As `RayCaster.cast_cameras`."""
        wp = self._wp
        k, p = len(origins), dirs.shape[1]
        if k == 0:
            return self._out(wp.empty((0, p), dtype=float, device=self.device), origins)
        if not isinstance(max_dist, torch.Tensor):
            max_dist = np.broadcast_to(np.asarray(np.inf if max_dist is None else max_dist, np.float32), (p,))
        out = wp.empty((k, p), dtype=float, device=self.device)
        wp.launch(self._k["cast_cameras"], dim=(k, p), device=self.device,
                  inputs=[self._mesh.id, self._arr(self._centred(origins), wp.vec3),
                          self._arr(rot, wp.mat33), self._arr(dirs, wp.vec3), self._arr(cam_ids, int),
                          self._arr(max_dist, float)], outputs=[out])
        return self._out(out, origins)

    def _centred(self, origins):
        """Origins in the centred mesh's frame (float64 until here, so far from the origin keeps millimetres)."""
        if isinstance(origins, torch.Tensor):
            if self._offset_t is None or self._offset_t.device != origins.device:  # once, not a host copy per cast
                self._offset_t = torch.as_tensor(self.offset, device=origins.device)
            return origins - self._offset_t.to(origins.dtype)
        return np.asarray(origins) - self.offset

    @property
    def uses_packets(self) -> bool:
        return False

    def close(self) -> None:
        """Nothing to stop: Warp frees the BVH with the arrays."""


def top_surface(caster, z_top: float) -> Callable[[np.ndarray], np.ndarray]:
    """A height function (world xy (..., 2) -> heights (...)) by rays straight down from `z_top` onto a caster's
    mesh, for `sample_elevation`: the top surface an elevation map samples. Where no ray hits: 0, the border's top."""
    def heights(xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=np.float64)
        flat = xy.reshape(-1, 2)
        origins = np.c_[flat, np.full(len(flat), z_top)]
        dirs = np.broadcast_to(np.array([0.0, 0.0, -1.0]), origins.shape)
        t = caster.cast(origins, np.ascontiguousarray(dirs))
        return np.where(np.isfinite(t), z_top - t, 0.0).reshape(xy.shape[:-1])

    return heights
