"""Observation groups of Table 1, computed only for the groups a config asks for (experts never pay for depth)."""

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
    target_pos: np.ndarray
    target_heading: np.ndarray
    heading: np.ndarray
    time_left: np.ndarray
    terrain_id: np.ndarray


def proprio(state: State, default_pose: np.ndarray, last_action: np.ndarray) -> np.ndarray:
    out = np.empty((state.base_pos.shape[0], PROPRIO.size), dtype=np.float32)
    out[:, PROPRIO.slice("base_lin_vel")] = state.lin_vel_b
    out[:, PROPRIO.slice("base_ang_vel")] = state.ang_vel_b
    out[:, PROPRIO.slice("projected_gravity")] = state.gravity_b
    out[:, PROPRIO.slice("joint_pos")] = state.joint_pos - default_pose
    out[:, PROPRIO.slice("joint_vel")] = state.joint_vel
    out[:, PROPRIO.slice("last_action")] = last_action
    return out


def command(state: State, task: TaskView) -> np.ndarray:
    out = np.empty((state.base_pos.shape[0], COMMAND.size), dtype=np.float32)
    delta = task.target_pos - state.base_pos
    out[:, COMMAND.slice("target_pos")][:, :2] = rotate_yaw(task.heading, delta[:, :2])
    out[:, COMMAND.slice("target_pos")][:, 2] = delta[:, 2]
    err = wrap_angle(task.target_heading - task.heading)
    out[:, COMMAND.slice("heading_error")] = np.stack([np.sin(err), np.cos(err)], axis=1)
    out[:, COMMAND.slice("time_left")][:, 0] = np.maximum(task.time_left, 0.0)
    return out


def add_proprio_noise(obs: np.ndarray, noise: ObsNoise, rng: np.random.Generator) -> np.ndarray:
    if not noise.enabled:
        return obs
    width = np.zeros(PROPRIO.size, dtype=np.float32)
    for name in ("base_lin_vel", "base_ang_vel", "projected_gravity", "joint_pos", "joint_vel"):
        width[PROPRIO.slice(name)] = getattr(noise, name)
    return obs + (rng.uniform(-1.0, 1.0, size=obs.shape) * width).astype(np.float32)


class ObservationBuilder:
    """Computes the requested groups from one state; sensors are created lazily by the env and passed in."""

    def __init__(self, groups: tuple[str, ...], heights_fn, scan=None, depth=None, noise: ObsNoise | None = None,
                 rng: np.random.Generator | None = None):
        self.groups, self.heights_fn, self.scan, self.depth = groups, heights_fn, scan, depth
        self.noise, self.rng = noise or ObsNoise(enabled=False), rng or np.random.default_rng(0)
        self.depth_changed: np.ndarray | None = None

    def _elevation(self, state: State, task: TaskView, spec) -> np.ndarray:
        from sim.sensors.elevation import sample_elevation

        h = sample_elevation(self.heights_fn, state.base_pos, task.heading, spec).reshape(state.base_pos.shape[0], -1)
        if self.noise.enabled and self.noise.elevation > 0:
            h = h + self.rng.uniform(-self.noise.elevation, self.noise.elevation, size=h.shape)
        return h.astype(np.float32)

    def build(self, state: State, task: TaskView, default_pose: np.ndarray, last_action: np.ndarray,
              depth_images: np.ndarray | None = None) -> TensorDict:
        n = state.base_pos.shape[0]
        out: dict[str, torch.Tensor] = {}
        for g in self.groups:
            if g == "proprio":
                x = add_proprio_noise(proprio(state, default_pose, last_action), self.noise, self.rng)
            elif g == "command":
                x = command(state, task)
            elif g == "elevation_fine":
                x = self._elevation(state, task, ELEVATION_FINE)
            elif g == "elevation_coarse":
                x = self._elevation(state, task, ELEVATION_COARSE)
            elif g == "scan":
                x = self.scan.sample(state.base_pos, task.heading).astype(np.float32)
            elif g == "depth":
                x = depth_images
            elif g == "terrain_id":
                x = task.terrain_id.astype(np.float32).reshape(n, 1)
            else:
                raise KeyError(g)
            out[g] = torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32))
        return TensorDict(out, batch_size=[n])
