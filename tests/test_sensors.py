"""Depth stream timing (15 Hz, per-camera delay, changed mask), the horizontal scan and the elevation maps."""

import numpy as np
import pytest
import trimesh

from sim.layout import ELEVATION_COARSE, ELEVATION_FINE, ElevationGridSpec
from sim.math import yaw_quat
from sim.sensors.depth import DepthCameras
from sim.sensors.elevation import grid_points, sample_elevation
from sim.sensors.noise import DepthNoiseConfig, DepthNoiseModel
from sim.sensors.raycast import RayCaster
from sim.sensors.scan import LidarScan
from sim.sensors.stream import DepthStream

CLIP_ONLY = DepthNoiseConfig(edge_noise=False, holes=False, blind_spot=False, blur=False)


def world():
    g = trimesh.creation.box((40, 40, 1.0))
    g.apply_translation((0, 0, -0.5))
    wall = trimesh.creation.box((0.2, 6.0, 2.0))
    wall.apply_translation((2.1, 0, 1.0))  # wall face at x = 2.0
    return trimesh.util.concatenate([g, wall])


def make_stream(n, cfg=None, delay=(0.0, 0.04), seed=0):
    rng = np.random.default_rng(seed)
    cams = DepthCameras(RayCaster(world()), width=16, height=12)
    noise = DepthNoiseModel(cfg or DepthNoiseConfig(image_hw=(12, 16)), n, cams.num_cams, rng)
    return cams, DepthStream(cams, noise, n, policy_dt=0.02, rate_hz=15.0, delay_range_s=delay, rng=rng)


def poses(n, x=0.0):
    return np.c_[np.full(n, x), np.linspace(-1, 1, n), np.full(n, 0.55)], yaw_quat(np.zeros(n))


# ---- depth stream ----------------------------------------------------------------------------------------------------

def test_stream_updates_at_15hz_and_changed_mask_is_consistent():
    n, steps = 6, 300  # 6 s of policy steps at 50 Hz
    _, stream = make_stream(n)
    pos, quat = poses(n)
    first = stream.reset(np.arange(n), pos, quat).copy()
    assert first.shape == (n, 4, 12, 16) and (first <= 2.0).all()
    count = np.zeros((n, 4), dtype=int)
    prev = first
    for _ in range(steps):
        images, changed = stream.step(pos, quat)
        assert changed.shape == (n, 4) and changed.dtype == bool
        np.testing.assert_array_equal(images[~changed], prev[~changed])  # unchanged frames are really unchanged
        count += changed
        prev = images.copy()
    # 15 Hz over 6 s = 90 frames per camera (one more or less from phase and delay)
    assert np.abs(count - 90).max() <= 1
    assert stream.renders == n * 4 + count.sum() + stream._has_pending.sum()


def clip_only(img):
    """The clip step alone, as the stream applies it with CLIP_ONLY (deterministic)."""
    out = np.where(np.isfinite(img) & (img >= 0.15), img, 2.0)
    return np.minimum(out, 2.0).astype(np.float32)


def test_stream_delay_holds_frames_back():
    # the robot walks towards a wall; with clip-only noise a frame identifies the step it was rendered at
    n, steps, v = 4, 60, 0.01
    cfg = DepthNoiseConfig(**{**CLIP_ONLY.model_dump(), "image_hw": (12, 16)})
    for delay, lags in (((0.0, 0.0), {0}), ((0.03, 0.03), {1, 2})):
        cams, stream = make_stream(n, cfg=cfg, delay=delay)
        pos, quat = poses(n)
        stream.reset(np.arange(n), pos, quat)
        rendered = [clip_only(cams.render(poses(n, v * k)[0], quat)) for k in range(steps + 1)]
        seen = set()
        for k in range(1, steps + 1):
            images, changed = stream.step(poses(n, v * k)[0], quat)
            for e in np.nonzero(changed[:, 0])[0]:  # front upper: the only camera that sees the wall move
                src = [j for j in range(k + 1) if np.array_equal(rendered[j][e, 0], images[e, 0])]
                assert len(src) == 1, "a delivered frame must be exactly one rendered at an earlier step"
                seen.add(k - src[0])
        assert seen == lags, (delay, seen)


def test_far_plane_leaves_the_noisy_images_unchanged():
    # rays stop at the noise model's max_depth when it clips: beyond it a pixel reads max_depth either way
    n = 4
    pos, quat = poses(n, x=-1.5)
    cams, bounded = make_stream(n, seed=3)
    _, free = make_stream(n, seed=3)
    free.far_plane = None
    assert bounded.far_plane == 2.0
    raw = cams.render(pos, quat)
    assert (np.isfinite(raw) & (raw > 2.0)).any()  # the far plane does cut rays here
    np.testing.assert_array_equal(bounded.reset(np.arange(n), pos, quat), free.reset(np.arange(n), pos, quat))
    for k in range(20):
        p = poses(n, x=-1.5 + 0.02 * k)[0]
        (a, ca), (b, cb) = bounded.step(p, quat), free.step(p, quat)
        np.testing.assert_array_equal(ca, cb)
        np.testing.assert_array_equal(a, b)
    _, unclipped = make_stream(n, cfg=DepthNoiseConfig(image_hw=(12, 16), clip=False))
    assert unclipped.far_plane is None  # without the clip step, far depths are kept: no far plane


def test_stream_reset_is_per_env_and_validates():
    n = 3
    _, stream = make_stream(n)
    pos, quat = poses(n)
    stream.reset(np.arange(n), pos, quat)
    for _ in range(5):
        stream.step(pos, quat)
    t_before = stream.time.copy()
    stream.reset(np.array([1]), pos[[1]], quat[[1]])
    assert stream.time[1] == 0.0 and stream.time[0] == t_before[0]
    cams = DepthCameras(RayCaster(world()), width=16, height=12)
    noise = DepthNoiseModel(DepthNoiseConfig(image_hw=(12, 16)), n, 4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="delay_range_s"):
        DepthStream(cams, noise, n, delay_range_s=(0.0, 0.1), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="rate_hz"):
        DepthStream(cams, noise, n, rate_hz=60.0, rng=np.random.default_rng(0))


# ---- scan ------------------------------------------------------------------------------------------------------------

def test_scan_sees_wall_in_the_heading_frame():
    scan = LidarScan(RayCaster(world()), num_rays=12, max_range=6.0)
    base = np.array([[0.5, 0.0, 0.5], [0.5, 0.0, 0.5]])
    r = scan.sample(base, np.array([0.0, np.pi / 2]))
    assert r.shape == (2, 12) and r.dtype == np.float32
    assert r[0, 0] == pytest.approx(1.5, abs=1e-5)  # straight ahead to the face at x = 2
    assert r[0, 1] == pytest.approx(1.5 / np.cos(np.pi / 6), abs=1e-4)  # 30 deg to the left
    assert r[0, 6] == 6.0  # behind: nothing within range
    assert r[1, 9] == pytest.approx(1.5, abs=1e-5)  # heading +y: the wall is at -90 deg
    assert r[1, 0] == 6.0


# ---- elevation -------------------------------------------------------------------------------------------------------

def test_grid_points_order_and_shape():
    for spec in (ELEVATION_FINE, ELEVATION_COARSE):
        pts = grid_points(spec)
        assert pts.shape == (spec.shape[0] * spec.shape[1], 2)
    pts = grid_points(ELEVATION_FINE).reshape(*ELEVATION_FINE.shape, 2)
    np.testing.assert_allclose(pts[0, 0], [-1.0, -0.5])
    np.testing.assert_allclose(pts[0, 1], [-1.0, -0.4])  # y is the fast axis
    np.testing.assert_allclose(pts[-1, -1], [1.0, 0.5])


def test_sample_elevation_on_a_slope():
    def slope(xy):
        return 0.2 * xy[..., 0]

    spec = ElevationGridSpec(2.0, 1.0, 0.5)
    base = np.array([[1.0, 2.0, 0.8], [1.0, 2.0, 0.8]])
    h = sample_elevation(slope, base, np.array([0.0, np.pi / 2]), spec)
    assert h.shape == (2, 5, 3) and h.dtype == np.float32
    x = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
    np.testing.assert_allclose(h[0], (0.8 - 0.2 * (1.0 + x))[:, None].repeat(3, 1), atol=1e-6)
    # heading +y: forward offsets change world y only; lateral offset +y_b points to world -x
    yb = np.array([-0.5, 0.0, 0.5])
    np.testing.assert_allclose(h[1], (0.8 - 0.2 * (1.0 - yb))[None, :].repeat(5, 0), atol=1e-6)
    deep = sample_elevation(lambda xy: np.full(xy.shape[:-1], -10.0), base, np.zeros(2), spec)
    assert (deep == 1.5).all()
