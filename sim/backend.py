"""Physics backends: N robots on one world, seen through (N, ...) arrays. `BatchBackend` steps them with
`mujoco.batch.Batch` on CPU threads; `sim.backend_warp.WarpBackend` with MuJoCo Warp (CPU or CUDA).

The env only calls `set_targets`, `step`, `reset`, `apply_push`, `randomize` and reads `state()` and `nan_resets`;
`make_backend` picks one from the env config. Nothing else of MuJoCo leaks into the env.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError

from sim.math import quat_to_mat, to_body
from sim.model import ModelIndex
from sim.robot import RobotSpec


@dataclass
class State:
    """One policy-step snapshot; world-frame unless the name says `_b` (base frame)."""

    base_pos: np.ndarray
    base_quat: np.ndarray
    rot: np.ndarray
    lin_vel_b: np.ndarray
    ang_vel_b: np.ndarray
    lin_vel_w: np.ndarray
    gravity_b: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    torque: np.ndarray  # applied (clipped at the effort limit)
    torque_desired: np.ndarray  # PD output before clipping, for the torque-limit term
    foot_force: np.ndarray  # (N, feet) contact force norm
    foot_vel: np.ndarray  # (N, feet, 3)
    collision: np.ndarray  # (N,) any knee/shank contact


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


def batched_state(q: np.ndarray, v: np.ndarray, ctrl: np.ndarray, sd: np.ndarray, actuator_force: np.ndarray,
                  idx: ModelIndex, kp: np.ndarray, kd: np.ndarray) -> State:
    """A State (fresh arrays) from (N, ...) qpos, qvel, ctrl, sensordata and actuator forces of any backend."""
    quat = q[:, 3:7].copy()
    rot = quat_to_mat(quat)
    lin_w = v[:, 0:3].copy()
    jp, jv = q[:, idx.joint_qpos], v[:, idx.joint_qvel]
    tau_des = kp * (ctrl - jp) - kd * jv
    forces = sd[:, idx.foot_force[:, 1:]]  # (N, feet, 3)
    return State(
        base_pos=q[:, 0:3].copy(),
        base_quat=quat,
        rot=rot,
        lin_vel_b=to_body(rot, lin_w),
        ang_vel_b=v[:, 3:6].copy(),  # a free joint's angular velocity is already in the body frame
        lin_vel_w=lin_w,
        gravity_b=to_body(rot, np.broadcast_to(np.array([0.0, 0.0, -1.0]), lin_w.shape)),
        joint_pos=jp,
        joint_vel=jv,
        torque=actuator_force.copy(),
        torque_desired=tau_des,
        foot_force=np.linalg.norm(forces, axis=-1),
        foot_vel=sd[:, idx.foot_vel],
        collision=(sd[:, idx.collision_touch] > 0).any(1),
    )


class BatchBackend:
    device = "cpu"

    def __init__(self, model: mujoco.MjModel, index: ModelIndex, robot: RobotSpec, num_envs: int,
                 nthread: int = 0):
        self.model, self.index, self.robot = model, index, robot
        self.num_envs = num_envs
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
        self.nan_resets = np.zeros(num_envs, dtype=bool)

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
    def set_targets(self, joint_targets: np.ndarray) -> None:
        self._ctrl[:] = joint_targets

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
        self.nan_resets = bad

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
        return batched_state(self._qpos, self._qvel, self._ctrl, self._sensordata, self._actuator_force, self.index,
                             self._kp, self._kd)
