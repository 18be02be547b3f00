"""Reward terms of the paper's Table 2, each a function of one step's `RewardInputs`, named as in the table.

The env multiplies each term by its weight (and dt, legged_gym's convention) and logs every term separately.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from sim.backend import State
from sim.config import RewardConfig
from sim.math import wrap_angle


@dataclass
class RewardInputs:
    state: State
    prev: State
    targets: np.ndarray  # q*_t, joint position targets
    prev_targets: np.ndarray
    target_pos: np.ndarray  # r*, world (N, 3)
    target_heading: np.ndarray  # psi*
    heading: np.ndarray  # psi
    time_left: np.ndarray  # t*
    at_target: np.ndarray  # S_L
    terminated: np.ndarray
    dt: float
    default_pose: np.ndarray
    velocity_limit: float
    effort_limit: float
    cfg: RewardConfig
    shaping_progress: float = 0.0  # 0 -> 1: exploration fades out, penalties come in (RewardConfig)


def _distance(x: RewardInputs) -> np.ndarray:
    return np.linalg.norm(x.state.base_pos[:, :2] - x.target_pos[:, :2], axis=1)


def _in_window(x: RewardInputs) -> np.ndarray:
    return (x.time_left < x.cfg.tracking_window_s).astype(np.float64)


def track_position(x: RewardInputs) -> np.ndarray:
    return _in_window(x) * (1.0 - 0.5 * _distance(x))


def track_heading(x: RewardInputs) -> np.ndarray:
    return _in_window(x) * (1.0 - 0.5 * np.abs(wrap_angle(x.heading - x.target_heading)))


def joint_velocity(x: RewardInputs) -> np.ndarray:
    return np.sum(x.state.joint_vel ** 2, axis=1)


def torque(x: RewardInputs) -> np.ndarray:
    return np.sum(x.state.torque ** 2, axis=1)


def joint_velocity_limit(x: RewardInputs) -> np.ndarray:
    return np.sum(np.maximum(np.abs(x.state.joint_vel) - x.velocity_limit, 0.0), axis=1)


def torque_limit(x: RewardInputs) -> np.ndarray:
    # The applied torque is clipped by the actuator, so the PD demand is what can exceed the limit.
    return np.sum(np.maximum(np.abs(x.state.torque_desired) - x.effort_limit, 0.0), axis=1)


def base_acceleration(x: RewardInputs) -> np.ndarray:
    dv = (x.state.lin_vel_b - x.prev.lin_vel_b) / x.dt
    dw = (x.state.ang_vel_b - x.prev.ang_vel_b) / x.dt
    return np.sum(dv ** 2, axis=1) + 0.02 * np.sum(dw ** 2, axis=1)


def feet_acceleration(x: RewardInputs) -> np.ndarray:
    return np.sum(np.linalg.norm((x.state.foot_vel - x.prev.foot_vel) / x.dt, axis=-1), axis=1)


def action_rate(x: RewardInputs) -> np.ndarray:
    return np.sum((x.targets - x.prev_targets) ** 2, axis=1)


def feet_force(x: RewardInputs) -> np.ndarray:
    return np.sum(np.maximum(x.state.foot_force - x.cfg.feet_force_threshold, 0.0) ** 2, axis=1)


def dont_wait(x: RewardInputs) -> np.ndarray:
    return (np.linalg.norm(x.state.lin_vel_b, axis=1) < x.cfg.dont_wait_speed).astype(np.float64)


def stand_at_target(x: RewardInputs) -> np.ndarray:
    return x.at_target * np.linalg.norm(x.state.joint_pos - x.default_pose, axis=1)


def collision(x: RewardInputs) -> np.ndarray:
    return x.state.collision.astype(np.float64)


def termination(x: RewardInputs) -> np.ndarray:
    return x.terminated.astype(np.float64)


def move_to_target(x: RewardInputs) -> np.ndarray:
    """Exploration term (Rudin et al. 2022): cosine between base velocity and the direction to the target."""
    to_target = x.target_pos[:, :2] - x.state.base_pos[:, :2]
    v = x.state.lin_vel_w[:, :2]
    cos = np.sum(v * to_target, 1) / (np.linalg.norm(v, axis=1) * np.linalg.norm(to_target, axis=1) + 1e-6)
    far = _distance(x) > 0.25  # at the target, standing still is right
    return np.where(far, cos * np.minimum(np.linalg.norm(v, axis=1), 1.0), 0.0)


def velocity_to_target(x: RewardInputs) -> np.ndarray:
    """Exploration term in legged_gym's velocity-tracking form: exp(-|v_xy - v*|^2 / sigma^2), v* pointing at the
    target at the course speed (zero once there). Unlike `move_to_target` it pays something for standing, so a fall
    (which ends the episode) costs the reward that would have followed — the signal that teaches not to fall."""
    to_target = x.target_pos[:, :2] - x.state.base_pos[:, :2]
    dist = np.linalg.norm(to_target, axis=1, keepdims=True)
    speed = x.cfg.target_speed
    if x.cfg.brake_distance is not None:
        speed = speed * np.minimum(dist / x.cfg.brake_distance, 1.0)
    v_ref = np.where(dist > 0.25, to_target / np.maximum(dist, 1e-6) * speed, 0.0)
    err = np.sum((x.state.lin_vel_w[:, :2] - v_ref) ** 2, axis=1)
    return np.exp(-err / x.cfg.velocity_sigma ** 2)


TERMS: dict[str, Callable[[RewardInputs], np.ndarray]] = {f.__name__: f for f in (
    track_position, track_heading, joint_velocity, torque, joint_velocity_limit, torque_limit, base_acceleration,
    feet_acceleration, action_rate, feet_force, dont_wait, stand_at_target, collision, termination, move_to_target,
    velocity_to_target)}


EXPLORATION = ("move_to_target", "velocity_to_target")
# motion-quality penalties (RewardConfig.penalty_start_scale); the task terms (tracking, don't wait, stand at target,
# termination) always count in full
REGULARIZERS = ("joint_velocity", "torque", "joint_velocity_limit", "torque_limit", "base_acceleration",
                "feet_acceleration", "action_rate", "feet_force", "collision")


def compute(x: RewardInputs) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Total reward and each weighted term (for logging)."""
    scale = x.dt if x.cfg.scale_by_dt else 1.0
    p, start = x.shaping_progress, x.cfg.penalty_start_scale
    total = np.zeros(x.state.base_pos.shape[0])
    terms = {}
    for name, weight in x.cfg.weights.items():
        if weight == 0.0:
            continue
        value = weight * scale * TERMS[name](x)
        if name in EXPLORATION:
            value = value * (1.0 - p)
        elif name in REGULARIZERS:  # grow to their full weight as shaping fades
            value = value * (start + (1.0 - start) * p)
        terms[name] = value
        if name not in x.cfg.unclipped:
            total += value
    if x.cfg.only_positive:
        total = np.maximum(total, 0.0)
    for name in x.cfg.unclipped:
        total += terms.get(name, 0.0)
    return total, terms
