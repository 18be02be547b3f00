"""Observation layout: named groups made of named segments, looked up by name, never by raw index.

Groups follow the paper's Table 1. `layout_hash` fingerprints a layout so a checkpoint trained on another layout is
refused with both layouts named.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

JOINT_NAMES = tuple(f"{leg}_{j}" for leg in ("LF", "RF", "LH", "RH") for j in ("HAA", "HFE", "KFE"))
NUM_JOINTS = len(JOINT_NAMES)


@dataclass(frozen=True)
class Segment:
    name: str
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        n = 1
        for s in self.shape:
            n *= s
        return n


@dataclass(frozen=True)
class Group:
    """One observation group; its tensor is the concatenation of its flattened segments (except `depth`)."""

    name: str
    segments: tuple[Segment, ...]

    @property
    def size(self) -> int:
        return sum(s.size for s in self.segments)

    def slice(self, segment: str) -> slice:
        start = 0
        for s in self.segments:
            if s.name == segment:
                return slice(start, start + s.size)
            start += s.size
        raise KeyError(f"group {self.name!r} has no segment {segment!r}; has {[s.name for s in self.segments]}")


@dataclass(frozen=True)
class ElevationGridSpec:
    """A square-cell grid centred on the base, x forward: length_x by length_y metres at `resolution`."""

    length_x: float
    length_y: float
    resolution: float

    @property
    def shape(self) -> tuple[int, int]:
        return (int(round(self.length_x / self.resolution)) + 1, int(round(self.length_y / self.resolution)) + 1)


ELEVATION_FINE = ElevationGridSpec(2.0, 1.0, 0.1)  # expert, 21 x 11
ELEVATION_COARSE = ElevationGridSpec(6.0, 3.0, 0.5)  # critic, 13 x 7
SCAN_RAYS = 12  # one ray per 30 degrees
DEPTH_SHAPE = (4, 32, 48)  # cameras x height x width

PROPRIO = Group("proprio", (
    Segment("base_lin_vel", (3,)),
    Segment("base_ang_vel", (3,)),
    Segment("projected_gravity", (3,)),
    Segment("joint_pos", (NUM_JOINTS,)),  # relative to the default pose
    Segment("joint_vel", (NUM_JOINTS,)),
    Segment("last_action", (NUM_JOINTS,)),
))
COMMAND = Group("command", (
    Segment("target_pos", (3,)),  # r* - r, in the base's yaw frame
    Segment("heading_error", (2,)),  # sin, cos of psi* - psi
    Segment("time_left", (1,)),  # t*
))
ELEVATION_FINE_GROUP = Group("elevation_fine", (Segment("heights", ELEVATION_FINE.shape),))
ELEVATION_COARSE_GROUP = Group("elevation_coarse", (Segment("heights", ELEVATION_COARSE.shape),))
SCAN = Group("scan", (Segment("ranges", (SCAN_RAYS,)),))
DEPTH = Group("depth", (Segment("images", DEPTH_SHAPE),))
TERRAIN_ID = Group("terrain_id", (Segment("id", (1,)),))

GROUPS: dict[str, Group] = {g.name: g for g in (
    PROPRIO, COMMAND, ELEVATION_FINE_GROUP, ELEVATION_COARSE_GROUP, SCAN, DEPTH, TERRAIN_ID)}

# Table 1 of the paper: which groups each network sees (rsl_rl `obs_groups`).
EXPERT_OBS = ("proprio", "command", "elevation_fine")
STUDENT_OBS = ("proprio", "command", "depth")
CRITIC_OBS = ("proprio", "command", "elevation_fine", "elevation_coarse", "scan")


def group_shape(name: str) -> tuple[int, ...]:
    """Per-env tensor shape of a group: depth keeps its image shape, everything else is flat."""
    return DEPTH_SHAPE if name == "depth" else (GROUPS[name].size,)


def layout(groups: tuple[str, ...] | list[str]) -> dict[str, list[int]]:
    return {g: list(group_shape(g)) for g in groups}


def layout_hash(groups: dict[str, list[int]]) -> str:
    """Fingerprint of {group: shape} plus segment names, for refusing incompatible checkpoints."""
    desc = {g: [shape, [s.name for s in GROUPS[g].segments] if g in GROUPS else []] for g, shape in sorted(groups.items())}
    return hashlib.sha256(json.dumps(desc, sort_keys=True).encode()).hexdigest()[:16]
