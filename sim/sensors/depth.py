"""Pinhole depth cameras ray-cast against the static world mesh.

Camera frame (`sim.robot.CameraMount`): x along the optical axis, y left, z up (the base frame's convention), so a
mount with zero pitch and yaw looks straight ahead. Image row 0 is the top, column 0 the left edge (the stereo blind
spot of a D435 is on the left). Pixels hold z-depth (distance along the optical axis), as a RealSense reports it,
not ray length. The robot's own legs are not in the scene (as in Isaac Lab's ray-cast camera).
"""

from __future__ import annotations

import numpy as np

from sim.math import quat_to_mat
from sim.robot import ANYMAL_D_MOUNTS, CameraMount
from sim.sensors.raycast import RayCaster


class DepthCameras:
    """Renders every mount of every env in one ray-cast batch; `render_subset` renders only chosen (env, camera) pairs.

    `max_depth` (m) bounds the rays: anything farther along the optical axis is reported as inf, which costs nothing
    when the noise model clips there anyway (and saves Embree traversal).
    """

    def __init__(self, caster: RayCaster, mounts: list[CameraMount] | tuple[CameraMount, ...] = ANYMAL_D_MOUNTS,
                 width: int = 48, height: int = 32, hfov_deg: float = 87.0, vfov_deg: float = 58.0,
                 max_depth: float | None = None) -> None:
        if not mounts:
            raise ValueError("DepthCameras: needs at least one CameraMount")
        if not (0 < hfov_deg < 180 and 0 < vfov_deg < 180):
            raise ValueError(f"DepthCameras: field of view must be in (0, 180) deg, got {hfov_deg} x {vfov_deg}")
        if width < 1 or height < 1:
            raise ValueError(f"DepthCameras: image size must be positive, got {width} x {height}")
        self.caster = caster
        self.mounts = tuple(mounts)
        self.width, self.height = int(width), int(height)
        self.hfov_deg, self.vfov_deg = float(hfov_deg), float(vfov_deg)
        self.max_depth = max_depth
        # Pixel centres on the image plane at unit focal distance: u to the right, v downwards.
        u = (np.arange(self.width) + 0.5) / self.width * 2 - 1
        v = (np.arange(self.height) + 0.5) / self.height * 2 - 1
        vv, uu = np.meshgrid(v, u, indexing="ij")
        rays = np.stack([np.ones_like(uu), -uu * np.tan(np.deg2rad(hfov_deg) / 2),
                         -vv * np.tan(np.deg2rad(vfov_deg) / 2)], -1).reshape(-1, 3)
        norm = np.linalg.norm(rays, axis=1)
        self.ray_dirs_cam = rays / norm[:, None]  # (P, 3) unit, camera frame, row-major over (H, W)
        self.z_per_t = 1.0 / norm  # z-depth = ray length * cos(angle to the axis)
        self._mount_rot = np.stack([m.rotation() for m in self.mounts])  # (C, 3, 3)
        self.mount_pos = np.array([m.position for m in self.mounts], dtype=np.float64)  # (C, 3)
        # Ray directions of each mount in the base frame, so a render is one rotation per (env, camera).
        self.dirs_base = np.einsum("cij,pj->cpi", self._mount_rot, self.ray_dirs_cam).astype(np.float32)  # (C, P, 3)
        self.z_per_t32 = self.z_per_t.astype(np.float32)

    @property
    def num_cams(self) -> int:
        return len(self.mounts)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.num_cams, self.height, self.width)

    def render(self, base_pos: np.ndarray, base_quat: np.ndarray, max_depth: float | None = None) -> np.ndarray:
        """(N, 3) positions and (N, 4) w x y z orientations -> (N, C, H, W) float32 z-depth, inf where no hit."""
        n = len(base_pos)
        env_ids = np.repeat(np.arange(n), self.num_cams)
        cam_ids = np.tile(np.arange(self.num_cams), n)
        return self.render_subset(base_pos, base_quat, env_ids, cam_ids, max_depth).reshape(n, *self.shape)

    def render_subset(self, base_pos: np.ndarray, base_quat: np.ndarray, env_ids: np.ndarray,
                      cam_ids: np.ndarray, max_depth: float | None = None) -> np.ndarray:
        """Render only the pairs (env_ids[k], cam_ids[k]) -> (K, H, W); base_pos/base_quat are indexed by env id.

        `max_depth` is a far plane for this call (the nearer of it and the cameras' own applies): z-depth beyond it
        reads inf. A consumer that clips at a range anyway (the noise model) loses nothing and saves Embree work.
        """
        env_ids = np.asarray(env_ids, dtype=np.int64).ravel()
        cam_ids = np.asarray(cam_ids, dtype=np.int64).ravel()
        if env_ids.shape != cam_ids.shape:
            raise ValueError(f"render_subset: env_ids and cam_ids must pair up, got {env_ids.shape} / {cam_ids.shape}")
        k = len(env_ids)
        if k == 0:
            return np.zeros((0, self.height, self.width), dtype=np.float32)
        q = np.asarray(base_quat, dtype=np.float64)[env_ids]
        rot = quat_to_mat(q / np.linalg.norm(q, axis=-1, keepdims=True))  # (K, 3, 3)
        pos = np.asarray(base_pos, dtype=np.float64)[env_ids]
        origins = pos + np.einsum("kij,kj->ki", rot, self.mount_pos[cam_ids])  # (K, 3)
        far = [d for d in (self.max_depth, max_depth) if d is not None]
        tfar = (min(far) / self.z_per_t).astype(np.float32) if far else None  # (P,): ray length at the far plane
        depth = self.caster.cast_cameras(origins, rot, self.dirs_base, cam_ids, max_dist=tfar)
        depth *= self.z_per_t32
        return depth.reshape(k, self.height, self.width)
