"""Depth cameras as the policy sees them: 15 Hz frames, each camera with its own phase and latency, on a 50 Hz policy.

Camera (env e, cam c) captures at t = phase + k / rate_hz. A capture that falls inside a policy step is rendered
(from the state at the end of that step, i.e. at most one policy step late) and noised, then held back until
capture time + delay; only then does it replace the frame the policy sees. Phase and delay are drawn per env and
camera at reset. Only the cameras due in a step are rendered, which is what makes depth affordable on a CPU.
When the noise model clips, rays stop at its `max_depth` (far plane): what lies beyond reads `max_depth` either way,
and the shorter rays save ~20-30 % of the ray casting.
"""

from __future__ import annotations

import numpy as np

from sim.sensors.depth import DepthCameras
from sim.sensors.noise import DepthNoiseModel

_EPS = 1e-9  # float slack so a capture exactly on a step boundary counts once


def check_stream(cameras, noise, num_envs: int, policy_dt: float, rate_hz: float,
                 delay_range_s: tuple[float, float], rng, name: str = "DepthStream") -> float:
    """A stream's settings checked against its cameras and noise model; returns the frame period (s)."""
    if rng is None:
        raise ValueError(f"{name}: pass a seeded np.random.Generator as rng")
    period = 1.0 / rate_hz if rate_hz > 0 else 0.0
    if not (0 < rate_hz and period >= policy_dt - _EPS):
        raise ValueError(f"{name}: rate_hz must be in (0, 1/policy_dt = {1 / policy_dt:g}], got {rate_hz}")
    lo, hi = delay_range_s
    if not (0 <= lo <= hi < period):
        raise ValueError(f"{name}: delay_range_s must satisfy 0 <= low <= high < 1/rate_hz = {period:.4f} s "
                         f"(one frame in flight per camera), got {delay_range_s}")
    if noise.num_envs != num_envs or noise.num_cams != cameras.num_cams:
        raise ValueError(f"{name}: noise model is for {noise.num_envs} envs x {noise.num_cams} cams, "
                         f"stream for {num_envs} x {cameras.num_cams}")
    if tuple(noise.cfg.image_hw) != (cameras.height, cameras.width):
        raise ValueError(f"{name}: noise config image_hw {tuple(noise.cfg.image_hw)} != camera image "
                         f"{(cameras.height, cameras.width)}")
    return period


def reset_draws(stream, env_ids, base_pos, base_quat) -> tuple[np.ndarray, ...]:
    """A reset's host part, shared by both streams: (ids, those envs' poses, first captures, delays), the draws from
    the stream's numpy generator in this order (none for no ids)."""
    ids = np.asarray(env_ids, dtype=np.int64).ravel()
    base_pos, base_quat = np.asarray(base_pos), np.asarray(base_quat)
    if len(ids) == 0:
        return ids, base_pos, base_quat, None, None
    if len(base_pos) != len(ids):
        base_pos, base_quat = base_pos[ids], base_quat[ids]
    shape = (len(ids), stream.cameras.num_cams)
    return (ids, base_pos, base_quat, stream.rng.uniform(0.0, stream.period, shape),
            stream.rng.uniform(*stream.delay_range_s, shape))


class DepthStream:
    """Holds the latest delivered noisy frame per env and camera; `step` returns them with a changed mask."""

    on_device = False  # host arrays in and out (Embree, numpy); the GPU's is `stream_torch.DeviceDepthStream`

    def __init__(self, cameras: DepthCameras, noise: DepthNoiseModel, num_envs: int, policy_dt: float = 0.02,
                 rate_hz: float = 15.0, delay_range_s: tuple[float, float] = (0.0, 0.04),
                 rng: np.random.Generator | None = None) -> None:
        period = check_stream(cameras, noise, num_envs, policy_dt, rate_hz, delay_range_s, rng)
        lo, hi = delay_range_s
        self.cameras, self.noise, self.num_envs = cameras, noise, int(num_envs)
        self.policy_dt, self.period, self.delay_range_s, self.rng = float(policy_dt), period, (lo, hi), rng
        n, c = self.num_envs, cameras.num_cams
        shape = (n, *cameras.shape)
        self.images = np.full(shape, noise.cfg.max_depth, dtype=np.float32)  # what the policy sees
        self._pending = np.zeros(shape, dtype=np.float32)  # rendered, not yet delivered
        self._has_pending = np.zeros((n, c), dtype=bool)
        self._release = np.zeros((n, c))  # delivery time of the pending frame
        self.time = np.zeros(n)  # seconds since the env's reset
        self.next_capture = np.zeros((n, c))
        self.delay = np.zeros((n, c))
        self.renders = 0  # frames rendered so far (for benchmarks and tests)
        self.far_plane = noise.cfg.max_depth if noise.cfg.clip else None

    def reset(self, env_ids: np.ndarray, base_pos: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
        """New phase, delay and noise state for these envs, and a fresh frame from every camera, delivered at once.

        base_pos / base_quat are those envs' poses ((len(env_ids), ...)), or all envs' ((num_envs, ...)).
        Returns the new images of those envs.
        """
        ids, base_pos, base_quat, phase, delay = reset_draws(self, env_ids, base_pos, base_quat)
        if len(ids) == 0:
            return self.images[ids]
        c = self.cameras.num_cams
        self.time[ids] = 0.0
        self.next_capture[ids], self.delay[ids] = phase, delay
        self._has_pending[ids] = False
        self.noise.reset(ids)
        frames = self.cameras.render(base_pos, base_quat, self.far_plane)
        self.images[ids] = self.noise.apply(frames, env_ids=ids)
        self.renders += frames.shape[0] * c
        return self.images[ids]

    def step(self, base_pos: np.ndarray, base_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance one policy step with all envs' poses (N, 3), (N, 4) -> (images (N, C, H, W), changed (N, C)).

        `changed[e, c]` is True where a new frame was delivered this step; elsewhere the image is the same as
        the previous step's. The images are a copy (6 MB at 256 envs), so an observation kept by the caller is never
        overwritten by a later step.
        """
        t_new = self.time + self.policy_dt
        tn = t_new[:, None] + _EPS
        # deliver what was in flight first: a capture later in this step may overwrite it
        changed = self._has_pending & (self._release <= tn)
        self.images[changed] = self._pending[changed]
        self._has_pending &= ~changed
        due = self.next_capture <= tn
        if due.any():
            env_ids, cam_ids = np.nonzero(due)
            frames = self.cameras.render_subset(base_pos, base_quat, env_ids, cam_ids, self.far_plane)
            self._pending[env_ids, cam_ids] = self.noise.apply(frames, env_ids=env_ids, cam_ids=cam_ids)
            self._release[due] = self.next_capture[due] + self.delay[due]
            self._has_pending |= due
            self.next_capture[due] += self.period
            self.renders += len(env_ids)
            now = due & (self._release <= tn)  # short delays arrive in the step they were captured
            self.images[now] = self._pending[now]
            self._has_pending &= ~now
            changed |= now
        self.time = t_new
        return self.images.copy(), changed
