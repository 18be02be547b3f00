"""Compile robot + terrain into one MjModel, adding the PD actuators and sensors the env reads.

Actuators and sensors are generated from the RobotSpec rather than written in the robot's MJCF, so another robot
only needs its bodies, joints and geoms. Robot geoms collide with the terrain only (no self-collision: contype 1 /
conaffinity 0 against the terrain's 0 / 1), which keeps contact counts and cost low; a geom the robot's MJCF gives
contype = conaffinity = 0 stays out of collisions (e.g. `anymal_d(leg_capsules=False)`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Callable, Literal

import mujoco
import numpy as np

from sim.robot import RobotSpec

SIM_DT = 0.005


@dataclass(frozen=True)
class Solver:
    """MuJoCo constraint-solver options of the compiled model; the defaults are the ones every committed policy was
    trained with (Newton, implicit-fast integration). On the walk world Newton converges in 1-2 iterations on average
    (5 at most), so fewer iterations buy nothing there; elliptic cones cost ~10 % more per step."""

    cone: Literal["pyramidal", "elliptic"] = "pyramidal"
    iterations: int = 100
    ls_iterations: int = 50
    tolerance: float = 1e-8

    def apply(self, option) -> None:
        option.cone = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}[
            self.cone]
        option.iterations, option.ls_iterations, option.tolerance = self.iterations, self.ls_iterations, self.tolerance


def flat_ground(spec: mujoco.MjSpec) -> None:
    """A plane: the terrain used by robot-only tests."""
    spec.worldbody.add_geom(name="terrain_plane", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50, 50, 0.1],
                            contype=0, conaffinity=1)


def _sensor_xml(robot: RobotSpec) -> str:
    force = [f'<contact name="force_{g}" geom1="{g}" data="found force" reduce="netforce"/>' for g in robot.foot_geoms]
    touch = [f'<contact name="touch_{g}" geom1="{g}" data="found"/>' for g in robot.collision_geoms]
    vel = [f'<framelinvel name="vel_{g}" objtype="geom" objname="{g}"/>' for g in robot.foot_geoms]
    pos = [f'<framepos name="pos_{g}" objtype="geom" objname="{g}"/>' for g in robot.foot_geoms]
    return "<sensor>" + "".join(force + touch + vel + pos) + "</sensor>"


def _actuator_xml(robot: RobotSpec) -> str:
    e = robot.effort_limit
    return "<actuator>" + "".join(
        f'<position name="{j}" joint="{j}" kp="{robot.stiffness}" kv="{robot.damping}" forcerange="{-e} {e}"/>'
        for j in robot.joint_names) + "</actuator>"


@dataclass(frozen=True)
class ModelIndex:
    """Addresses into qpos/qvel/sensordata, resolved once by name so the env never uses raw indices."""

    base_body: int
    joint_qpos: np.ndarray  # (12,)
    joint_qvel: np.ndarray
    foot_force: np.ndarray  # (feet, 4): found, force xyz
    collision_touch: np.ndarray  # (geoms,)
    foot_vel: np.ndarray  # (feet, 3)
    foot_pos: np.ndarray  # (feet, 3)

    def on(self, device) -> ModelIndex:
        """The same addresses as index tensors on `device`: indexing the state there costs no host copy."""
        import torch

        return replace(self, **{f.name: torch.as_tensor(getattr(self, f.name), device=device) for f in fields(self)
                                if f.name != "base_body"})


def _sensor_slice(model: mujoco.MjModel, name: str) -> np.ndarray:
    s = model.sensor(name)
    return np.arange(s.adr[0], s.adr[0] + s.dim[0])


def build_model(robot: RobotSpec, add_terrain: Callable[[mujoco.MjSpec], None] = flat_ground,
                solver: Solver = Solver()) -> tuple[mujoco.MjModel, ModelIndex]:
    xml = robot.mjcf.rstrip()
    if not xml.endswith("</mujoco>"):
        raise ValueError(f"robot {robot.name}: MJCF must end with </mujoco>")
    xml = xml[: -len("</mujoco>")] + _actuator_xml(robot) + _sensor_xml(robot) + "</mujoco>"
    spec = mujoco.MjSpec.from_string(xml)
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity:
            geom.contype, geom.conaffinity = 1, 0
    spec.option.timestep = SIM_DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    solver.apply(spec.option)
    add_terrain(spec)
    model = spec.compile()
    joints = [model.joint(j) for j in robot.joint_names]
    index = ModelIndex(
        base_body=model.body(robot.base_body).id,
        joint_qpos=np.array([j.qposadr[0] for j in joints]),
        joint_qvel=np.array([j.dofadr[0] for j in joints]),
        foot_force=np.stack([_sensor_slice(model, f"force_{g}") for g in robot.foot_geoms]),
        collision_touch=np.concatenate([_sensor_slice(model, f"touch_{g}") for g in robot.collision_geoms]),
        foot_vel=np.stack([_sensor_slice(model, f"vel_{g}") for g in robot.foot_geoms]),
        foot_pos=np.stack([_sensor_slice(model, f"pos_{g}") for g in robot.foot_geoms]),
    )
    return model, index
