"""Observation groups of Table 1, computed only for the groups a config asks for (experts never pay for depth).

Proprio, command and elevation maps are computed in torch on the state's device; the scan and depth cameras cast
their rays on the host (Embree) and come back as tensors. The noise is drawn from the env's numpy generator, so a
seed gives the same observations wherever the physics runs on the host. On a GPU the scan's rays (Warp) and the
per-step noise (a torch generator there) stay on the device: the same episodes for a seed, other noise samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict

from sim.backend import State
from sim.config import ObsNoise
from sim.layout import COMMAND, ELEVATION_COARSE, ELEVATION_FINE, PROPRIO
from sim.math import rotate_yaw, wrap_angle


@dataclass
class TaskView:
    target_pos: torch.Tensor
    target_heading: torch.Tensor
    heading: torch.Tensor
    time_left: torch.Tensor
    terrain_id: torch.Tensor  # (N, 1) float32


def proprio(state: State, default_pose: torch.Tensor, last_action: torch.Tensor) -> torch.Tensor:
    """Table 1's proprioception, float32 in PROPRIO's order."""
    parts = (state.lin_vel_b, state.ang_vel_b, state.gravity_b, state.joint_pos - default_pose, state.joint_vel)
    return torch.cat([p.float() for p in parts] + [last_action.float()], dim=1)


def command(state: State, task: TaskView) -> torch.Tensor:
    """Target position in the yaw frame, heading error as (sin, cos) and time left, float32 in COMMAND's order."""
    delta = task.target_pos - state.base_pos
    err = wrap_angle(task.target_heading - task.heading)
    out = torch.cat([rotate_yaw(task.heading, delta[:, :2]), delta[:, 2:3], err.sin()[:, None], err.cos()[:, None],
                     task.time_left.clamp(min=0.0)[:, None]], dim=1)
    return out.float()


def _noise_widths(noise: ObsNoise) -> np.ndarray:
    width = np.zeros(PROPRIO.size, dtype=np.float32)
    for name in ("base_lin_vel", "base_ang_vel", "projected_gravity", "joint_pos", "joint_vel"):
        width[PROPRIO.slice(name)] = getattr(noise, name)
    return width


def uniform(low: float, high: float, shape: tuple[int, ...], device, rng: np.random.Generator,
            generator: torch.Generator | None = None) -> torch.Tensor:
    """Uniform draws on `device`: from the env's numpy generator (the host path: the same samples on every device),
    or from `generator` on the device itself (a GPU's path: nothing is copied up per step). float64, as numpy's."""
    if generator is None:
        return torch.from_numpy(rng.uniform(low, high, size=shape)).to(device)
    return torch.rand(shape, generator=generator, device=device, dtype=torch.float64) * (high - low) + low


def _on(x, device) -> torch.Tensor:
    if isinstance(x, torch.Tensor):  # a sensor on the device already
        return x.to(device=device, dtype=torch.float32)
    return torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)).to(device)


class ObservationBuilder:
    """Computes the requested groups from one state; sensors are created lazily by the env and passed in."""

    def __init__(self, groups: tuple[str, ...], heights_fn, scan=None, depth=None, noise: ObsNoise | None = None,
                 rng: np.random.Generator | None = None, generator: torch.Generator | None = None):
        self.groups, self.heights_fn, self.scan, self.depth = groups, heights_fn, scan, depth
        # on a GPU: the noise drawn there, the scan's rays cast from the state's tensors (no host copies)
        self.generator, self.on_device = generator, generator is not None
        self.noise, self.rng = noise or ObsNoise(enabled=False), rng or np.random.default_rng(0)
        self.depth_changed: np.ndarray | None = None
        self._widths: torch.Tensor | None = None  # the proprio noise's half-widths, once on the state's device

    def _proprio_noise(self, obs: torch.Tensor) -> torch.Tensor:
        if not self.noise.enabled:
            return obs
        if self._widths is None or self._widths.device != obs.device:
            self._widths = torch.from_numpy(_noise_widths(self.noise)).to(obs.device)
        draw = uniform(-1.0, 1.0, tuple(obs.shape), obs.device, self.rng, self.generator)
        return obs + (draw * self._widths).float()

    def _elevation(self, state: State, task: TaskView, spec) -> torch.Tensor:
        from sim.sensors.elevation import sample_elevation

        h = sample_elevation(self.heights_fn, state.base_pos, task.heading, spec).reshape(state.base_pos.shape[0], -1)
        if self.noise.enabled and self.noise.elevation > 0:
            e = self.noise.elevation
            h = h + uniform(-e, e, tuple(h.shape), h.device, self.rng, self.generator)
        return h.float()

    def build(self, state: State, task: TaskView, default_pose: torch.Tensor, last_action: torch.Tensor,
              depth_images: np.ndarray | None = None) -> TensorDict:
        n, device = state.base_pos.shape[0], state.base_pos.device
        out: dict[str, torch.Tensor] = {}
        for g in self.groups:
            if g == "proprio":
                x = self._proprio_noise(proprio(state, default_pose, last_action))
            elif g == "command":
                x = command(state, task)
            elif g == "elevation_fine":
                x = self._elevation(state, task, ELEVATION_FINE)
            elif g == "elevation_coarse":
                x = self._elevation(state, task, ELEVATION_COARSE)
            elif g == "scan":
                pose = (state.base_pos, task.heading)
                x = _on(self.scan.sample(*(pose if self.on_device else (p.cpu().numpy() for p in pose))), device)
            elif g == "depth":
                x = _on(depth_images, device)
            elif g == "terrain_id":
                x = task.terrain_id
            else:
                raise KeyError(g)
            out[g] = x.contiguous()
        return TensorDict(out, batch_size=[n])
