"""`DepthStream` on the physics' device: the GPU path of the depth cameras, the same schedule in torch.

Same contract and the same schedule as `sim.sensors.stream` (15 Hz frames, a phase and a delay per env and camera,
delivery at capture + delay), with every per-step array a tensor on the device: poses come in as the physics'
tensors, the due cameras' rays go to a `WarpRayCaster` on that device without a copy, `DeviceDepthNoise` noises
them there, and the images stay there for the policy. What is read per step is the number of due cameras (the
size of one `nonzero`), so only those are rendered. A reset's phases, delays and noise state are drawn from the
env's numpy generator, as the numpy stream does, so a seed gives the same schedule on every device.
"""

from __future__ import annotations

import numpy as np
import torch

from sim.math import quat_to_mat
from sim.sensors.depth import DepthCameras
from sim.sensors.noise_torch import DeviceDepthNoise
from sim.sensors.stream import _EPS, check_stream, reset_draws


class DeviceDepthStream:
    """The latest delivered noisy frame per env and camera, on `device`; `step` returns them with a changed mask."""

    on_device = True  # the env hands it the physics' tensors, not host copies

    def __init__(self, cameras: DepthCameras, noise: DeviceDepthNoise, num_envs: int, device: str,
                 policy_dt: float = 0.02, rate_hz: float = 15.0, delay_range_s: tuple[float, float] = (0.0, 0.04),
                 rng: np.random.Generator | None = None) -> None:
        period = check_stream(cameras, noise, num_envs, policy_dt, rate_hz, delay_range_s, rng, "DeviceDepthStream")
        self.cameras, self.noise, self.num_envs, self.device = cameras, noise, int(num_envs), device
        self.policy_dt, self.period, self.delay_range_s, self.rng = float(policy_dt), period, delay_range_s, rng
        n, c = self.num_envs, cameras.num_cams
        f64 = dict(dtype=torch.float64, device=device)
        self.images = torch.full((n, *cameras.shape), noise.cfg.max_depth, dtype=torch.float32, device=device)
        self._pending = torch.zeros_like(self.images)
        self._has_pending = torch.zeros((n, c), dtype=torch.bool, device=device)
        self._release = torch.zeros((n, c), **f64)
        self.time = torch.zeros(n, **f64)
        self.next_capture = torch.zeros((n, c), **f64)
        self.delay = torch.zeros((n, c), **f64)
        self.renders = 0
        self.far_plane = noise.cfg.max_depth if noise.cfg.clip else None
        # the cameras' constant geometry, once on the device
        self._dirs = torch.as_tensor(cameras.dirs_base, device=device)
        self._mount_pos = torch.as_tensor(cameras.mount_pos, device=device)
        self._z_per_t = torch.as_tensor(cameras.z_per_t32, device=device)
        far = [d for d in (cameras.max_depth, self.far_plane) if d is not None]  # the ray length there, as numpy's
        self._tfar = torch.as_tensor((min(far) / cameras.z_per_t).astype(np.float32), device=device) if far else None

    def render(self, base_pos: torch.Tensor, base_quat: torch.Tensor, env_ids: torch.Tensor,
               cam_ids: torch.Tensor) -> torch.Tensor:
        """The pairs (env_ids[k], cam_ids[k]) -> (K, H, W) float32 z-depth, as `DepthCameras.render_subset`."""
        q = base_quat.to(torch.float64)[env_ids]
        rot = quat_to_mat(q / q.norm(dim=-1, keepdim=True))
        origins = base_pos.to(torch.float64)[env_ids] + torch.einsum("kij,kj->ki", rot, self._mount_pos[cam_ids])
        depth = self.cameras.caster.cast_cameras(origins, rot, self._dirs, cam_ids, max_dist=self._tfar)
        return (depth * self._z_per_t).reshape(len(env_ids), self.cameras.height, self.cameras.width)

    def reset(self, env_ids: np.ndarray, base_pos: np.ndarray, base_quat: np.ndarray) -> torch.Tensor:
        """New phase, delay and noise state for these envs (host ids and reset poses), and a fresh frame from every
        camera, delivered at once. Returns those envs' images."""
        ids, base_pos, base_quat, phase, delay = reset_draws(self, env_ids, base_pos, base_quat)
        at = torch.as_tensor(ids, device=self.device)
        if len(ids) == 0:
            return self.images[at]
        c = self.cameras.num_cams
        self.time[at] = 0.0
        self.next_capture[at] = torch.as_tensor(phase, device=self.device)
        self.delay[at] = torch.as_tensor(delay, device=self.device)
        self._has_pending[at] = False
        self.noise.reset(ids)
        local = torch.arange(len(ids), device=self.device).repeat_interleave(c)
        cam_t = torch.arange(c, device=self.device).repeat(len(ids))
        frames = self.render(torch.as_tensor(base_pos, device=self.device),
                             torch.as_tensor(base_quat, device=self.device), local, cam_t)
        slots = at.repeat_interleave(c) * c + cam_t
        self.images[at] = self.noise.apply(frames, slots).reshape(len(ids), *self.cameras.shape)
        self.renders += len(ids) * c
        return self.images[at]

    def step(self, base_pos: torch.Tensor, base_quat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Advance one policy step with all envs' poses on the device -> (images (N, C, H, W), changed (N, C)), as
        `DepthStream.step`; the images are a copy."""
        t_new = self.time + self.policy_dt
        tn = t_new[:, None] + _EPS
        changed = self._has_pending & (self._release <= tn)
        self._deliver(changed)
        due = self.next_capture <= tn
        env_ids, cam_ids = due.nonzero(as_tuple=True)  # the step's one read: how many cameras are due
        if len(env_ids):
            frames = self.render(base_pos, base_quat, env_ids, cam_ids)
            self._pending[env_ids, cam_ids] = self.noise.apply(frames, env_ids * self.cameras.num_cams + cam_ids)
            self._release.copy_(torch.where(due, self.next_capture + self.delay, self._release))
            self._has_pending |= due
            self.next_capture.add_(due.to(torch.float64) * self.period)
            self.renders += len(env_ids)
            now = due & (self._release <= tn)  # short delays arrive in the step they were captured
            self._deliver(now)
            changed |= now
        self.time.copy_(t_new)
        return self.images.clone(), changed

    def _deliver(self, mask: torch.Tensor) -> None:
        # in place: the buffers stay normal tensors when a step runs under inference mode and a reset outside it
        self.images.copy_(torch.where(mask[:, :, None, None], self._pending, self.images))
        self._has_pending &= ~mask
