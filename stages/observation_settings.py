"""The observation settings a dataset is recorded with, and the check that a student reads the same ones.

Behaviour cloning on images rendered with another camera aim, image size or noise model teaches a student features
it never sees again, so the distill stage refuses such a dataset by field before it trains."""

from __future__ import annotations

import json
from typing import Any


def observation_settings(env, groups: tuple[str, ...] | list[str]) -> dict[str, Any]:
    """What shapes the observations of `groups` in `env` (a `ParkourEnv`): their sizes, the proprioceptive noise,
    and with depth the image, the cameras (mounts as rendered, field of view), frame rate, latency and noise model."""
    obs = env.get_observations()
    cfg = env.cfg
    out: dict[str, Any] = {"groups": {g: list(obs[g].shape[1:]) for g in groups}, "noise": cfg.noise.model_dump()}
    cams = getattr(env.depth, "cameras", None) if "depth" in groups else None
    if cams is not None:
        out.update({
            "depth_image": [cams.num_cams, cams.height, cams.width],
            "camera_fov_deg": [cams.hfov_deg, cams.vfov_deg],
            "camera_pitch_deg": {m.name: m.pitch_deg for m in cams.mounts},
            "camera_mounts": {m.name: {"position": list(m.position), "yaw_deg": m.yaw_deg} for m in cams.mounts},
            "depth_rate_hz": cfg.depth_rate_hz,
            "randomization.camera_delay_range_s": list(cfg.randomization.camera_delay_range_s),
            "depth_noise": cfg.depth_noise.model_dump()})
    return json.loads(json.dumps(out))  # tuples as lists: compared with a header read back from JSON


def _field(path: str) -> str:
    """The config field (or code constant) that sets a setting."""
    top = path.split(".", 1)[0]
    if top == "groups":
        return f"the observation group {path.split('.', 1)[1]!r}"
    if top == "depth_image":
        return "sim.layout.DEPTH_SHAPE"
    if top in ("camera_mounts", "camera_fov_deg"):
        return f"the robot's cameras, {path}"
    return f"env.{path}"


def _value(path: str, value: Any) -> str:
    if path == "depth_image" and isinstance(value, list) and len(value) == 3:
        return f"{value[2]}x{value[1]} ({value[0]} cameras)"
    return "none" if value is None else json.dumps(value)


def _flat(d: Any, prefix: str) -> dict[str, Any]:
    if not isinstance(d, dict) or prefix == "depth_image":
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}.{k}"))
    return out


ORDER = ("depth_image", "camera_pitch_deg", "camera_mounts", "camera_fov_deg", "depth_noise", "depth_rate_hz",
         "randomization.camera_delay_range_s", "noise", "groups")


def settings_mismatch(recorded: dict[str, Any], student: dict[str, Any]) -> str:
    """"" when a student reading with `student` settings may learn from data recorded with `recorded`, else the
    first difference: "was recorded with <setting> X, the student reads Y (field F)". Groups the student does not
    read may be missing or differ."""
    for top in ORDER:
        if top not in student:
            continue
        rec = _flat(recorded.get(top), top)
        for path, value in _flat(student[top], top).items():
            if top == "groups" and path not in rec:
                return f"holds no group {path.split('.', 1)[1]!r}, which the student reads (record config obs_groups)"
            if rec.get(path) != value:
                name = "depth image" if path == "depth_image" else path
                return (f"was recorded with {name} {_value(path, rec.get(path))}, the student reads "
                        f"{_value(path, value)} (field {_field(path)})")
    return ""
