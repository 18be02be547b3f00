"""Batched rotation helpers on numpy arrays or torch tensors (the env's device). Quaternions are MuJoCo's (w, x, y, z).

Each helper runs on what it is given: numpy in, numpy out; a tensor in, a tensor out on the tensor's device. torch is
imported only when a tensor comes in, so `sim.config` (through `sim.rewards`) stays torch-free at import.
"""

from __future__ import annotations

import numpy as np


def xp(x):
    """The array module of x: torch for a tensor, numpy otherwise."""
    if type(x).__module__.startswith("torch"):
        import torch

        return torch
    return np


def quat_to_mat(q):
    """(..., 4) unit quaternions -> (..., 3, 3) rotation matrices (body to world)."""
    m = xp(q)
    q = q if m is not np else np.asarray(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    return m.stack([
        1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
        2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
        2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
    ], -1).reshape(*q.shape[:-1], 3, 3)


def yaw_quat(yaw):
    """(...) yaw angles (rad) -> (..., 4) quaternions of rotations about z."""
    m = xp(yaw)
    yaw = yaw if m is not np else np.asarray(yaw, dtype=np.float64)
    zero = m.zeros_like(yaw)
    return m.stack([m.cos(yaw / 2), zero, zero, m.sin(yaw / 2)], -1)


def mat_yaw(rot):
    """Heading of the body x-axis projected on the ground plane."""
    return xp(rot).arctan2(rot[:, 1, 0], rot[:, 0, 0])


def wrap_angle(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def to_body(rot, v):
    """World vectors (N, 3) into the body frame: R^T v."""
    return xp(rot).einsum("nji,nj->ni", rot, v)


def rotate_yaw(yaw, xy):
    """World (N, 2) vectors into the yaw frame of each env."""
    m = xp(yaw)
    c, s = m.cos(yaw), m.sin(yaw)
    return m.stack([c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]], -1)
