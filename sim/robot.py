"""Robot spec (pydantic) and the ANYmal-D-class MJCF built from it.

The env only reads a `RobotSpec`: joint names, default pose, gains, limits, the foot and knee/shank geoms and the
camera mounts. `anymal_d()` generates a primitive-geom model from the public figures; any
other MJCF robot works by filling a spec with its names (`RobotSpec(mjcf=..., ...)`), no code changes.
"""

from __future__ import annotations

import fnmatch
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim.layout import JOINT_NAMES

LEGS = ("LF", "RF", "LH", "RH")
ANYMAL_D = "anymal_d"  # the built-in robot's name: the base of the named variants (sim/variants.py)


class CameraMount(BaseModel):
    """A depth camera on the base. Its frame: x along the optical axis, y left, z up (the base frame's convention)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: str
    position: tuple[float, float, float]  # base frame, m
    pitch_deg: float = 0.0  # positive looks down
    yaw_deg: float = 0.0  # about the base z axis

    def rotation(self) -> np.ndarray:
        """Camera-to-base rotation: yaw about z after pitch about y (a positive y-rotation tilts +x down)."""
        p, y = np.deg2rad(self.pitch_deg), np.deg2rad(self.yaw_deg)
        ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
        rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
        return rz @ ry


class RobotSpec(BaseModel):
    """What the env needs to know about a legged robot. Keyed-by-pattern fields follow Isaac Lab's convention."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str
    mjcf: str = Field(description="MJCF of the robot alone: a free-floating base, hinge joints, no actuators or "
                                  "sensors (sim.model adds PD actuators and contact sensors from this spec)")
    base_body: str
    joint_names: tuple[str, ...]
    foot_geoms: tuple[str, ...]
    collision_geoms: tuple[str, ...] = Field(description="knee/shank geoms whose ground contact is penalised")
    default_joint_pos: dict[str, float] = Field(description="joint-name pattern -> default angle (rad)")
    stiffness: float = 80.0
    damping: float = 2.0
    effort_limit: float = 80.0
    velocity_limit: float = 8.5
    action_scale: float = 0.5
    nominal_base_height: float = 0.55  # measured: the PD stance sags ~8 cm below the kinematic 0.63 m
    cameras: tuple[CameraMount, ...] = ()

    @model_validator(mode="after")
    def _check(self) -> "RobotSpec":
        for j in self.joint_names:
            if not any(fnmatch.fnmatch(j, p) for p in self.default_joint_pos):
                raise ValueError(f"robot {self.name}: default_joint_pos has no pattern matching joint {j!r}")
        return self

    def default_pose(self) -> np.ndarray:
        """Default joint angles in `joint_names` order; the last matching pattern wins."""
        q = np.zeros(len(self.joint_names))
        for i, j in enumerate(self.joint_names):
            for pattern, value in self.default_joint_pos.items():
                if fnmatch.fnmatch(j, pattern):
                    q[i] = value
        return q

    @classmethod
    def from_yaml(cls, path: str | Path) -> "RobotSpec":
        """A user robot: YAML with the spec fields, `mjcf` being a path relative to the YAML file."""
        import yaml

        path = Path(path)
        data = yaml.safe_load(path.read_text())
        data["mjcf"] = (path.parent / data["mjcf"]).read_text()
        return cls(**data)


# ANYmal D public figures. Lengths in m, masses in kg.
_HIP_X, _HIP_Y = 0.30, 0.10  # HAA axis position on the base
_HFE_OFFSET = (0.06, 0.08)  # HFE relative to HAA: forward (front legs), outward
_THIGH, _SHANK, _FOOT_R = 0.285, 0.32, 0.03
_BASE_HALF = (0.28, 0.12, 0.09)
_MASS = {"base": 33.5, "hip": 2.0, "thigh": 1.7, "shank": 0.8}  # 33.5 + 4 * 4.5 = 51.5
_HAA_RANGE_LEFT = (-0.785, 0.611)
_DEFAULT_POSE = {"*_HAA": 0.0, "?F_HFE": 0.4, "?H_HFE": -0.4, "?F_KFE": -0.8, "?H_KFE": 0.8}
# The only definition of the depth cameras: training, evaluation and `parkour sim depth-demo` all render these. The
# rear pair is the front pair turned 180 deg about z, (x, y) -> (-x, -y), as the same module mounted backwards is.
ANYMAL_D_MOUNTS = (
    CameraMount(name="front_upper", position=(0.399, -0.025, -0.021), pitch_deg=15.0),
    CameraMount(name="front_lower", position=(0.368, -0.025, -0.060), pitch_deg=60.0),
    CameraMount(name="rear_upper", position=(-0.399, 0.025, -0.021), pitch_deg=15.0, yaw_deg=180.0),
    CameraMount(name="rear_lower", position=(-0.368, 0.025, -0.060), pitch_deg=60.0, yaw_deg=180.0),
)


def _leg_xml(leg: str, capsules: bool = True) -> str:
    fx = 1.0 if leg[1] == "F" else -1.0
    sy = 1.0 if leg[0] == "L" else -1.0
    lo, hi = _HAA_RANGE_LEFT if sy > 0 else (-_HAA_RANGE_LEFT[1], -_HAA_RANGE_LEFT[0])
    hx, hy = _HFE_OFFSET[0] * fx, _HFE_OFFSET[1] * sy
    m = _MASS
    limb = "robot" if capsules else "visual"  # thigh and shank capsules: colliding, or drawn only
    return f"""
      <body name="{leg}_hip" pos="{_HIP_X * fx} {_HIP_Y * sy} 0">
        <inertial pos="{hx / 2} {hy / 2} 0" mass="{m['hip']}" diaginertia="0.004 0.004 0.004"/>
        <joint name="{leg}_HAA" axis="1 0 0" range="{lo} {hi}"/>
        <body name="{leg}_thigh" pos="{hx} {hy} 0">
          <inertial pos="0 0 {-_THIGH / 2}" mass="{m['thigh']}" diaginertia="0.015 0.015 0.002"/>
          <joint name="{leg}_HFE" axis="0 1 0" range="-9.42 9.42"/>
          <geom name="{leg}_thigh" class="{limb}" type="capsule" fromto="0 0 -0.04 0 0 {-_THIGH + 0.04}" size="0.045"/>
          <body name="{leg}_shank" pos="0 0 {-_THIGH}">
            <inertial pos="0 0 {-_SHANK / 2}" mass="{m['shank']}" diaginertia="0.008 0.008 0.0005"/>
            <joint name="{leg}_KFE" axis="0 1 0" range="-9.42 9.42"/>
            <geom name="{leg}_knee" class="robot" type="sphere" size="0.05"/>
            <geom name="{leg}_shank" class="{limb}" type="capsule" fromto="0 0 -0.06 0 0 {-_SHANK + 0.07}" size="0.025"/>
            <geom name="{leg}_foot" class="foot" type="sphere" pos="0 0 {-_SHANK}" size="{_FOOT_R}"/>
          </body>
        </body>
      </body>"""


def _anymal_mjcf(leg_capsules: bool = True) -> str:
    legs = "".join(_leg_xml(leg, leg_capsules) for leg in LEGS)
    hx, hy, hz = _BASE_HALF
    cams = "\n".join(f'      <site name="cam_{c.name}" pos="{c.position[0]} {c.position[1]} {c.position[2]}"/>'
                     for c in ANYMAL_D_MOUNTS)
    return f"""<mujoco model="anymal_d">
  <compiler angle="radian"/>
  <default>
    <joint damping="0.0" armature="0.06" frictionloss="0.0"/>
    <default class="robot"><geom contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001" rgba="0.8 0.5 0.2 1"/></default>
    <default class="visual"><geom contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/></default>
    <default class="foot"><geom contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001" rgba="0.1 0.1 0.1 1"/></default>
  </default>
  <worldbody>
    <body name="base" pos="0 0 0.6">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="{_MASS['base']}" diaginertia="0.6 1.6 1.8"/>
      <geom name="base" class="robot" type="box" size="{hx} {hy} {hz}"/>
{cams}{legs}
    </body>
  </worldbody>
</mujoco>
"""


def anymal_d(stiffness: float = 80.0, damping: float = 2.0, effort_limit: float = 80.0,
             leg_capsules: bool = True) -> RobotSpec:
    """`leg_capsules=False`: only the sphere feet and knees (and the base) of the legs collide, as in MuJoCo's batch
    Go1 example; ~1.1x faster physics on the walk world, not what the
    committed policies had."""
    return RobotSpec(
        name=ANYMAL_D,
        mjcf=_anymal_mjcf(leg_capsules),
        base_body="base",
        joint_names=JOINT_NAMES,
        foot_geoms=tuple(f"{leg}_foot" for leg in LEGS),
        collision_geoms=tuple(f"{leg}_{p}" for leg in LEGS for p in ("knee", "shank")[:1 + leg_capsules]),
        default_joint_pos=_DEFAULT_POSE,
        stiffness=stiffness,
        damping=damping,
        effort_limit=effort_limit,
        cameras=ANYMAL_D_MOUNTS,
    )
