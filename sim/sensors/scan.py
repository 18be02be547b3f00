"""Horizontal, lidar-like scan for the critic (Table 1's Ls): it tells an overhang (table) from a wall or a box.

Rays leave the base position (plus `height`) horizontally in the base's yaw frame — roll and pitch are ignored, like
a gravity-aligned scan — one every 360 / num_rays degrees starting straight ahead, counter-clockwise.
"""

from __future__ import annotations

import numpy as np
import torch

from sim.sensors.raycast import RayCaster


class LidarScan:
    def __init__(self, caster: RayCaster, num_rays: int = 12, max_range: float = 6.0, height: float = 0.0) -> None:
        if num_rays < 1 or max_range <= 0:
            raise ValueError(f"LidarScan: need num_rays >= 1 and max_range > 0, got {num_rays}, {max_range}")
        self.caster, self.num_rays, self.max_range, self.height = caster, int(num_rays), float(max_range), float(height)
        self.angles = 2 * np.pi * np.arange(self.num_rays) / self.num_rays  # relative to the base heading
        self._angles_t: torch.Tensor | None = None  # the angles on the device of the tensors sampled

    def sample(self, base_pos: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """(N, 3) base positions, (N,) yaw -> (N, num_rays) float32 ranges, max_range where nothing is hit. Torch
        tensors (a caster on their device: `WarpRayCaster`) give a tensor there, without the host."""
        if isinstance(base_pos, torch.Tensor):
            return self._sample_tensor(base_pos, yaw)
        base_pos = np.asarray(base_pos, dtype=np.float64)
        n = len(base_pos)
        a = np.asarray(yaw, dtype=np.float64).reshape(n, 1) + self.angles[None, :]
        dirs = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], -1).reshape(-1, 3)
        origins = np.repeat(base_pos + np.array([0.0, 0.0, self.height]), self.num_rays, axis=0)
        r = self.caster.cast(origins, dirs, max_dist=self.max_range)
        return np.minimum(r, self.max_range).reshape(n, self.num_rays).astype(np.float32)

    def _sample_tensor(self, base_pos: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        n, pos = len(base_pos), base_pos.to(torch.float64)
        if self._angles_t is None or self._angles_t.device != pos.device:  # once, not a host copy per step
            self._angles_t = torch.as_tensor(self.angles, device=pos.device)
        a = yaw.to(torch.float64).reshape(n, 1) + self._angles_t[None, :]
        dirs = torch.stack([a.cos(), a.sin(), torch.zeros_like(a)], -1).reshape(-1, 3)
        origins = pos.repeat_interleave(self.num_rays, dim=0)
        origins[:, 2] += self.height
        r = self.caster.cast(origins, dirs, max_dist=self.max_range)
        return r.clamp(max=self.max_range).reshape(n, self.num_rays).to(torch.float32)
