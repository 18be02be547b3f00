"""Physics backend on MuJoCo Warp: the same MjModel as `BatchBackend`, N worlds in one `mujoco_warp` Data, on Warp's
CPU device or a CUDA GPU.

Live state is read through zero-copy views of the Warp arrays: numpy on the CPU device, torch tensors
(`wp.to_torch`) on CUDA. `state()` hands the env torch tensors on the backend's device as `BatchBackend` does (float64
on the CPU, as MuJoCo's; Warp's float32 on CUDA), so a CUDA step leaves its state on the GPU. Per-env randomisation
writes per-world model fields (`put_model(batch_sizes=…)`) and `set_const` refreshes what depends on them, as
`Batch.set_const` does.
"""

from __future__ import annotations

import numpy as np
import torch

from sim.backend import BackendError, State, batched_state
from sim.model import ModelIndex
from sim.robot import RobotSpec

# fields that differ per world: what `randomize` writes, and what `set_const` derives from body_mass
RANDOMIZED = ("geom_friction", "body_mass", "actuator_gainprm", "actuator_biasprm")
DERIVED = ("body_subtreemass", "body_invweight0", "dof_invweight0", "actuator_acc0")
# contacts a robot geom can make with the terrain per step, and constraint rows per contact (pyramidal, condim 3)
CONTACTS_PER_GEOM = 8
ROWS_PER_CONTACT = 4


def import_warp():
    """(warp, mujoco_warp), or a one-line error naming the extra that installs them."""
    try:
        import mujoco_warp
        import warp
    except ImportError as err:
        raise BackendError(f"env.backend: warp needs MuJoCo Warp ({err.name} is not installed): "
                           "pip install -e '.[gpu]'") from None
    warp.config.quiet = True
    warp.config.log_level = warp.LOG_WARNING  # kernel loads would print to stdout, which carries --json results
    return warp, mujoco_warp


def cuda_available() -> bool:
    try:
        wp, _ = import_warp()
    except BackendError:
        return False
    return wp.get_cuda_device_count() > 0


def buffer_sizes(model, index: ModelIndex) -> tuple[int, int]:
    """(nconmax, njmax) per world from the world itself: robot geoms that collide times the contacts each can make,
    four rows a contact, plus the joint limits."""
    robot_geoms = int(sum(1 for g in range(model.ngeom) if model.geom_bodyid[g] != 0 and model.geom_contype[g]))
    nconmax = max(16, CONTACTS_PER_GEOM * robot_geoms)
    return nconmax, ROWS_PER_CONTACT * nconmax + int(model.njnt)


class WarpBackend:
    def __init__(self, model, index: ModelIndex, robot: RobotSpec, num_envs: int, device: str = "cpu",
                 nconmax: int | None = None, njmax: int | None = None):
        wp, mjw = import_warp()
        if device == "cuda" and wp.get_cuda_device_count() == 0:
            raise BackendError("env.device: cuda, but Warp finds no CUDA GPU here (use device: cpu or auto)")
        if device not in ("cpu", "cuda"):
            raise BackendError(f"env.device: the warp backend runs on cpu or cuda, got {device!r}")
        self._wp, self._mjw = wp, mjw
        self.model, self.index, self.robot, self.num_envs = model, index, robot, num_envs
        self.device = device
        self.nconmax, self.njmax = (nconmax, njmax) if nconmax and njmax else buffer_sizes(model, index)
        with wp.ScopedDevice(device):
            self.m = mjw.put_model(model, batch_sizes={f: num_envs for f in RANDOMIZED + DERIVED})
            self.d = mjw.make_data(model, nworld=num_envs, nconmax=self.nconmax, njmax=self.njmax)
        d = self.d
        self._qpos, self._qvel, self._ctrl = self._view(d.qpos), self._view(d.qvel), self._view(d.ctrl)
        self._time, self._xfrc = self._view(d.time), self._view(d.xfrc_applied)
        self._sensordata, self._actuator_force = self._view(d.sensordata), self._view(d.actuator_force)
        self._overflow = self._view(d.overflow)
        self._buffer_flags = int(mjw.OverflowType.NEFC | mjw.OverflowType.NJMAX_NNZ | mjw.OverflowType.BROADPHASE
                                 | mjw.OverflowType.NARROWPHASE | mjw.OverflowType.CCD | mjw.OverflowType.HFIELD
                                 | mjw.OverflowType.NVMAX)
        self.default_pose = robot.default_pose()
        self._kp = np.full((num_envs, 1), robot.stiffness)
        self._kd = np.full((num_envs, 1), robot.damping)
        self.dtype = torch.float64 if device == "cpu" else torch.float32
        self._tindex = index.on(device)
        self._gains = self._on_device(self._kp, self._kd)
        self.nan_resets = torch.zeros(num_envs, dtype=torch.bool, device=device)
        self._graphs: dict[int, object] = {}

    # --- device arrays ---
    def _view(self, arr):
        """A zero-copy view of a Warp array: numpy on the CPU device, a torch tensor on CUDA."""
        return arr.numpy() if self.device == "cpu" else self._wp.to_torch(arr)

    def _put(self, x, like):
        """Host values or tensors as something that can be written into the view `like`."""
        if self.device == "cpu":
            return np.asarray(x)
        if isinstance(x, torch.Tensor):
            return x.to(like.device, like.dtype if x.is_floating_point() else None)
        x = np.ascontiguousarray(x)  # broadcast (zero-stride) arrays become real ones before the copy to the GPU
        return torch.as_tensor(x, device=like.device, dtype=like.dtype if x.dtype.kind == "f" else None)

    def _host(self, x) -> np.ndarray:
        return x if self.device == "cpu" else x.cpu().numpy()

    def _on_device(self, *arrays: np.ndarray) -> tuple[torch.Tensor, ...]:
        return tuple(torch.as_tensor(a, dtype=self.dtype, device=self.device) for a in arrays)

    def _tensor(self, x) -> torch.Tensor:
        """A view as a tensor on the device, in the state's dtype (a copy only where the dtype differs)."""
        return (torch.from_numpy(x) if self.device == "cpu" else x).to(self.dtype)

    # --- randomisation (per env, drawn once by the env) ---
    def randomize(self, friction: np.ndarray, added_mass: np.ndarray, motor_strength: np.ndarray) -> None:
        m, model = self.m, self.model
        fr, mass = self._view(m.geom_friction), self._view(m.body_mass)
        gain, bias = self._view(m.actuator_gainprm), self._view(m.actuator_biasprm)
        robot_geoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] != 0])
        base = self.index.base_body
        self._kp = (self.robot.stiffness * motor_strength)[:, None]
        self._kd = (self.robot.damping * motor_strength)[:, None]
        self._gains = self._on_device(self._kp, self._kd)
        fr[:, self._put(robot_geoms, fr), 0] = self._put(np.repeat(friction[:, None], len(robot_geoms), 1), fr)
        mass[:, base] = self._put(model.body_mass[base] + added_mass, mass)
        gain[:, :, 0] = self._put(np.broadcast_to(self._kp, (self.num_envs, model.nu)), gain)
        bias[:, :, 1] = self._put(np.broadcast_to(-self._kp, (self.num_envs, model.nu)), bias)
        bias[:, :, 2] = self._put(np.broadcast_to(-self._kd, (self.num_envs, model.nu)), bias)
        with self._wp.ScopedDevice(self.device):
            self._mjw.set_const(self.m, self.d)

    # --- control ---
    def set_targets(self, joint_targets: np.ndarray) -> None:
        self._ctrl[:] = self._put(joint_targets, self._ctrl)

    def _refresh(self) -> None:
        """Position- and velocity-stage quantities (poses, velocity sensors) of the current state, as
        `Batch.step/forward(stage=mjSTAGE_VEL)` leave them; contact sensors keep the last step's values."""
        from mujoco_warp._src import smooth

        mjw, m, d = self._mjw, self.m, self.d
        mjw.fwd_kinematics(m, d)
        smooth.com_vel(m, d)
        mjw.sensor_pos(m, d)
        mjw.sensor_vel(m, d)

    def _substeps(self, nstep: int) -> None:
        for _ in range(nstep):
            self._mjw.step(self.m, self.d)
        self._refresh()

    def _advance(self, nstep: int) -> None:
        wp = self._wp
        with wp.ScopedDevice(self.device):
            if self.device == "cpu":
                self._substeps(nstep)
                return
            # on CUDA the policy step is one captured graph, replayed (as mujoco_warp's own benchmark runs it)
            if nstep not in self._graphs:
                with wp.ScopedCapture() as capture:
                    self._substeps(nstep)
                self._graphs[nstep] = capture.graph
            wp.capture_launch(self._graphs[nstep])

    def step(self, nstep: int) -> None:
        self._advance(nstep)
        self._check_overflow()
        q, v = self._tensor(self._qpos), self._tensor(self._qvel)
        # a diverged world keeps its NaNs until the env resets it; the other worlds are unaffected
        self.nan_resets = ~(torch.isfinite(q).all(1) & torch.isfinite(v).all(1))

    def bare_step(self, nstep: int) -> None:
        """Physics only, as `bench env` times it."""
        self._advance(nstep)

    def _check_overflow(self) -> None:
        flags = self._overflow & self._buffer_flags
        if bool(flags.any()):  # one flag crosses to the host per step, the per-world array only on overflow
            flags = self._host(flags)
            worlds = np.flatnonzero(flags)
            names = [f.name for f in self._mjw.OverflowType if f.value and f.value & int(np.bitwise_or.reduce(flags))
                     and f.name != "ALL"]
            raise BackendError(f"warp backend: {', '.join(names)} overflow in worlds {worlds[:8].tolist()} "
                               f"(nconmax={self.nconmax}, njmax={self.njmax} per world): the world needs larger "
                               "buffers (sim/backend_warp.py CONTACTS_PER_GEOM)")

    def apply_push(self, ids: np.ndarray, dv_xy: np.ndarray) -> None:
        v = self._qvel
        i = self._put(np.asarray(ids, np.int64), v)
        v[i, 0:2] += self._put(dv_xy, v)

    def reset(self, ids: np.ndarray, base_pos: np.ndarray, yaw_quat: np.ndarray, joint_pos: np.ndarray) -> None:
        if ids.size == 0:
            return
        wp, mjw = self._wp, self._mjw
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[ids] = True
        with wp.ScopedDevice(self.device):
            mjw.reset_data(self.m, self.d, wp.array(mask, dtype=bool))
        q, v, c = self._qpos, self._qvel, self._ctrl
        i = self._put(np.asarray(ids, np.int64), q)
        q[i, 0:3] = self._put(base_pos, q)
        q[i, 3:7] = self._put(yaw_quat, q)
        q[i[:, None], self._put(self.index.joint_qpos, q)[None, :]] = self._put(joint_pos, q)
        v[i] = 0.0
        c[i] = self._put(joint_pos, c)
        with wp.ScopedDevice(self.device):
            self._refresh()  # every world: the others' poses are recomputed unchanged

    # --- observation ---
    def qpos(self, i: int) -> np.ndarray:
        """Env i's generalized positions (a copy): what a renderer needs to draw it."""
        return np.array(self._host(self._qpos)[i], dtype=np.float64)

    def state(self) -> State:
        t = self._tensor
        return batched_state(t(self._qpos), t(self._qvel), t(self._ctrl), t(self._sensordata),
                             t(self._actuator_force), self._tindex, *self._gains)
