"""Batched rotation helpers on numpy arrays. Quaternions are MuJoCo's (w, x, y, z)."""

from __future__ import annotations

import numpy as np


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions -> (..., 3, 3) rotation matrices (body to world)."""
    q = np.asarray(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], axis=-1).reshape(*q.shape[:-1], 3, 3)


def yaw_quat(yaw: np.ndarray | float) -> np.ndarray:
    """(...) yaw angles (rad) -> (..., 4) quaternions of rotations about z."""
    yaw = np.asarray(yaw, dtype=np.float64)
    return np.stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)], axis=-1)


def mat_yaw(rot: np.ndarray) -> np.ndarray:
    """Heading of the body x-axis projected on the ground plane."""
    return np.arctan2(rot[:, 1, 0], rot[:, 0, 0])


def wrap_angle(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def to_body(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    """World vectors (N, 3) into the body frame: R^T v."""
    return np.einsum("nji,nj->ni", rot, v)


def rotate_yaw(yaw: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """World (N, 2) vectors into the yaw frame of each env."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]], axis=-1)
