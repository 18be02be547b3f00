"""Physics backends: N robots on one world, seen through (N, ...) arrays. `BatchBackend` steps them with
`mujoco.batch.Batch` on CPU threads; `sim.backend_warp.WarpBackend` with MuJoCo Warp (CPU or CUDA).

The env only calls `set_targets`, `step`, `reset`, `apply_push`, `randomize` and reads `state()` and `nan_resets`;
`make_backend` picks one from the env config. Nothing else of MuJoCo leaks into the env. `state()` and `nan_resets`
are torch tensors on the backend's device: the batch backend's arrays come to torch without a copy (`from_numpy`).
"""

from __future__ import annotations

import os
import sys
import warnings
from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from mujoco.batch import Batch, SimulationError

from sim.math import quat_to_mat, to_body
from sim.model import ModelIndex
from sim.robot import RobotSpec


@dataclass
class State:
    """One policy-step snapshot (tensors on the backend's device); world-frame unless the name says `_b` (base
    frame)."""

    base_pos: torch.Tensor
    base_quat: torch.Tensor
    rot: torch.Tensor
    lin_vel_b: torch.Tensor
    ang_vel_b: torch.Tensor
    lin_vel_w: torch.Tensor
    gravity_b: torch.Tensor
    joint_pos: torch.Tensor
    joint_vel: torch.Tensor
    torque: torch.Tensor  # applied (clipped at the effort limit)
    torque_desired: torch.Tensor  # PD output before clipping, for the torque-limit term
    foot_force: torch.Tensor  # (N, feet) contact force norm
    foot_vel: torch.Tensor  # (N, feet, 3)
    collision: torch.Tensor  # (N,) any knee/shank contact

    def numpy(self) -> State:
        """The same snapshot as host numpy arrays (for tools that compare or draw it)."""
        return State(**{k: v.detach().cpu().numpy() for k, v in vars(self).items()})


class BackendError(RuntimeError):
    """A backend that cannot run as configured (missing extra, no GPU, overflowing buffers)."""


def _say(message: str) -> None:
    print(message, file=sys.stderr)  # stdout carries the commands' JSON


def resolve_backend(backend: str, device: str, say=_say) -> tuple[str, str]:
    """(backend, device) to build from the config's `env.backend` / `env.device`. `auto` takes warp on a CUDA GPU
    when one is present and the `gpu` extra is installed, else the configured backend on the CPU, and says which."""
    if backend not in ("batch", "warp"):
        raise BackendError(f"env.backend: batch or warp, got {backend!r}")
    if device not in ("cpu", "cuda", "auto"):
        raise BackendError(f"env.device: cpu, cuda or auto, got {device!r}")
    if device == "auto":
        from sim.backend_warp import cuda_available

        if cuda_available():
            return "warp", "cuda"
        say(f"env.device auto: no CUDA GPU with MuJoCo Warp here, running the {backend} backend on the CPU")
        return backend, "cpu"
    if backend == "batch" and device == "cuda":
        raise BackendError("env.device: cuda needs env.backend: warp (mujoco.batch runs on CPU threads)")
    return backend, device


def make_backend(backend: str, device: str, model: mujoco.MjModel, index: ModelIndex, robot: RobotSpec,
                 num_envs: int, nthread: int = 0):
    """The backend an env config names; `backend`/`device` as `resolve_backend` returns them."""
    if backend == "warp":
        from sim.backend_warp import WarpBackend

        return WarpBackend(model, index, robot, num_envs, device=device)
    return BatchBackend(model, index, robot, num_envs, nthread=nthread)


def batched_state(q: torch.Tensor, v: torch.Tensor, ctrl: torch.Tensor, sd: torch.Tensor,
                  actuator_force: torch.Tensor, idx: ModelIndex, kp: torch.Tensor, kd: torch.Tensor) -> State:
    """A State (fresh tensors, on q's device) from (N, ...) qpos, qvel, ctrl, sensordata and actuator forces of any
    backend."""
    quat = q[:, 3:7].clone()
    rot = quat_to_mat(quat)
    lin_w = v[:, 0:3].clone()
    jp, jv = q[:, idx.joint_qpos], v[:, idx.joint_qvel]
    tau_des = kp * (ctrl - jp) - kd * jv
    forces = sd[:, idx.foot_force[:, 1:]]  # (N, feet, 3)
    return State(
        base_pos=q[:, 0:3].clone(),
        base_quat=quat,
        rot=rot,
        lin_vel_b=to_body(rot, lin_w),
        ang_vel_b=v[:, 3:6].clone(),  # a free joint's angular velocity is already in the body frame
        lin_vel_w=lin_w,
        gravity_b=-rot[:, 2, :],  # R^T (0, 0, -1)
        joint_pos=jp,
        joint_vel=jv,
        torque=actuator_force.clone(),
        torque_desired=tau_des,
        foot_force=torch.linalg.vector_norm(forces, dim=-1),
        foot_vel=sd[:, idx.foot_vel],
        collision=(sd[:, idx.collision_touch] > 0).any(1),
    )


def _view(a: np.ndarray) -> torch.Tensor:
    """A tensor over a bound array's memory. Output fields are read-only: the tensor is only read (torch warns that it
    could write)."""
    if a.flags.writeable:
        return torch.from_numpy(a)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return torch.from_numpy(a)


class BatchBackend:
    device = "cpu"

    def __init__(self, model: mujoco.MjModel, index: ModelIndex, robot: RobotSpec, num_envs: int,
                 nthread: int = 0):
        self.model, self.index, self.robot = model, index, robot
        self.num_envs = num_envs
        self._tindex = index.on("cpu")
        self.batch = Batch(model, nsim=num_envs, nthread=nthread or os.cpu_count() or 1)
        # Bind every field before the first step: output fields are only copied back once registered.
        b = self.batch
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._time, self._xfrc = b.bind("time"), b.bind("xfrc_applied")
        self._sensordata, self._actuator_force = b.bind("sensordata"), b.bind("actuator_force")
        self.default_pose = robot.default_pose()
        self._kp = np.full((num_envs, 1), robot.stiffness)
        self._kd = np.full((num_envs, 1), robot.damping)
        self._expected_time = np.zeros(num_envs)
        self.nan_resets = torch.zeros(num_envs, dtype=torch.bool)

    # --- randomisation (per env, drawn once by the env) ---
    def randomize(self, friction: np.ndarray, added_mass: np.ndarray, motor_strength: np.ndarray) -> None:
        fr = self.batch.expand("geom_friction")
        robot_geoms = np.array([g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] != 0])
        fr[:, robot_geoms, 0] = friction[:, None]
        mass = self.batch.expand("body_mass")
        mass[:, self.index.base_body] = self.model.body_mass[self.index.base_body] + added_mass
        gain, bias = self.batch.expand("actuator_gainprm"), self.batch.expand("actuator_biasprm")
        self._kp = (self.robot.stiffness * motor_strength)[:, None]
        self._kd = (self.robot.damping * motor_strength)[:, None]
        gain[:, :, 0] = self._kp
        bias[:, :, 1] = -self._kp
        bias[:, :, 2] = -self._kd
        self.batch.set_const()

    # --- control ---
    def set_targets(self, joint_targets: np.ndarray | torch.Tensor) -> None:
        self._ctrl[:] = np.asarray(joint_targets)  # a CPU tensor's memory, read in place

    def step(self, nstep: int) -> None:
        bad = ~(np.isfinite(self._qpos).all(1) & np.isfinite(self._qvel).all(1))
        try:
            self.batch.step(nstep=nstep, stage=mujoco.mjtStage.mjSTAGE_VEL)
        except SimulationError as err:  # those sims kept their old state; the env resets them
            bad[np.asarray(err.ids)] = True
        self._expected_time += nstep * self.model.opt.timestep
        # MuJoCo resets a diverged simulation to qpos0 by itself (mj_checkAcc); its clock going back reveals it.
        bad |= self._time < self._expected_time - 0.5 * self.model.opt.timestep
        bad |= ~(np.isfinite(self._qpos).all(1) & np.isfinite(self._qvel).all(1))
        self.nan_resets = torch.from_numpy(bad)

    def bare_step(self, nstep: int) -> None:
        """Physics only, as `bench env` times it."""
        self.batch.step(nstep=nstep, stage=mujoco.mjtStage.mjSTAGE_VEL)

    def apply_push(self, ids: np.ndarray, dv_xy: np.ndarray) -> None:
        self._qvel[ids, 0:2] += dv_xy

    def reset(self, ids: np.ndarray, base_pos: np.ndarray, yaw_quat: np.ndarray, joint_pos: np.ndarray) -> None:
        if ids.size == 0:
            return
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        q = self._qpos
        q[ids, 0:3] = base_pos
        q[ids, 3:7] = yaw_quat
        q[ids[:, None], self.index.joint_qpos[None, :]] = joint_pos
        self._qvel[ids] = 0.0
        self._ctrl[ids] = joint_pos
        self.batch.forward(ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._expected_time[ids] = self._time[ids]

    # --- observation ---
    def qpos(self, i: int) -> np.ndarray:
        """Env i's generalized positions (a copy): what a renderer needs to draw it."""
        return self._qpos[i].copy()

    def state(self) -> State:
        t = _view  # views of the bound arrays: batched_state copies what it keeps
        return batched_state(t(self._qpos), t(self._qvel), t(self._ctrl), t(self._sensordata),
                             t(self._actuator_force), self._tindex, t(self._kp), t(self._kd))
