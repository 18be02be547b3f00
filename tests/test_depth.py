"""Depth cameras (pinhole geometry on the ray caster) and the depth noise model, including the real-image path."""

import numpy as np
import pytest
import trimesh

from sim.math import quat_to_mat, yaw_quat
from sim.robot import ANYMAL_D_MOUNTS, CameraMount
from sim.sensors.depth import DepthCameras
from sim.sensors.noise import DepthNoiseConfig, DepthNoiseModel, matched_fov_deg, process_real
from sim.sensors.raycast import RayCaster

ALL_OFF = dict(clip=True, edge_noise=False, holes=False, blind_spot=False, blur=False)


def ground(size=40.0):
    g = trimesh.creation.box((size, size, 1.0))
    g.apply_translation((0, 0, -0.5))  # top face at z = 0
    return g


def with_box(center, extents):
    b = trimesh.creation.box(extents)
    b.apply_translation(center)
    return trimesh.util.concatenate([ground(), b])


def pitch_quat(theta):
    return np.array([np.cos(theta / 2), 0.0, np.sin(theta / 2), 0.0])


# ---- camera geometry -------------------------------------------------------------------------------------------------

def test_quaternion_convention_matches_mujoco_wxyz():
    r = quat_to_mat(yaw_quat(np.pi / 2))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    r = quat_to_mat(pitch_quat(np.deg2rad(30)))  # positive rotation about y tips the nose down
    assert (r @ [1, 0, 0])[2] < 0


@pytest.mark.parametrize("base_pitch_deg", [0.0, 10.0])
def test_flat_ground_centre_pixel_is_analytic(base_pitch_deg):
    # odd image size: the centre pixel lies exactly on the optical axis, so z-depth = camera height / sin(pitch)
    cams = DepthCameras(RayCaster(ground()), ANYMAL_D_MOUNTS, width=49, height=33)
    base = np.array([[3.0, -2.0, 0.55]])
    rot = quat_to_mat(yaw_quat(0.7)) @ quat_to_mat(pitch_quat(np.deg2rad(base_pitch_deg)))
    q = _mul(yaw_quat(0.7), pitch_quat(np.deg2rad(base_pitch_deg)))[None]  # the same rotation as a quaternion
    img = cams.render(base, q)
    assert img.shape == (1, 4, 33, 49) and img.dtype == np.float32
    for c, mount in enumerate(ANYMAL_D_MOUNTS[:2]):  # front cameras look down at the ground
        cam_z = base[0, 2] + (rot @ np.array(mount.position))[2]
        expect = cam_z / np.sin(np.deg2rad(mount.pitch_deg + base_pitch_deg))
        assert img[0, c, 16, 24] == pytest.approx(expect, rel=1e-4)
    # a camera pointing straight down sees a plane perpendicular to its axis: the same z-depth in every pixel
    down = DepthCameras(RayCaster(ground()), [CameraMount(name="down", position=(0.0, 0.0, 0.0), pitch_deg=90.0)])
    np.testing.assert_allclose(down.render(np.array([[0, 0, 1.25]]), yaw_quat(np.array([0.3]))), 1.25, rtol=1e-5)


def _mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def test_box_in_front_is_seen_by_front_camera_only():
    base, quat = np.array([[0.0, 0.0, 0.55]]), yaw_quat(np.array([0.0]))
    cams = DepthCameras(RayCaster(with_box((1.25, 0, 0.5), (0.5, 2.0, 1.0))), ANYMAL_D_MOUNTS, width=49, height=33)
    bare = DepthCameras(RayCaster(ground()), ANYMAL_D_MOUNTS, width=49, height=33)
    img, ref = cams.render(base, quat), bare.render(base, quat)
    # front upper: the centre ray meets the box face at x = 1.0 after 0.601 m forward, 15 deg down
    assert img[0, 0, 16, 24] == pytest.approx((1.0 - 0.399) / np.cos(np.deg2rad(15.0)), rel=1e-4)
    assert np.isinf(ref[0, 0, 0]).all() and np.isfinite(img[0, 0, 0]).all()  # the box fills the sky row
    np.testing.assert_allclose(img[0, 2:], ref[0, 2:], rtol=1e-5)  # rear cameras: unchanged
    # and turning the robot around moves the box into the rear cameras
    back = cams.render(base, yaw_quat(np.array([np.pi])))
    assert np.isfinite(back[0, 2, 0]).all()


def test_render_subset_matches_full_render():
    rng = np.random.default_rng(1)
    cams = DepthCameras(RayCaster(with_box((1.0, 0.5, 0.3), (0.4, 0.4, 0.6))), width=24, height=16)
    pos = np.c_[rng.uniform(-0.5, 0.5, (5, 2)), np.full(5, 0.55)]
    quat = yaw_quat(rng.uniform(-np.pi, np.pi, 5))
    full = cams.render(pos, quat)
    env_ids, cam_ids = np.array([4, 0, 2, 2]), np.array([1, 3, 0, 2])
    np.testing.assert_array_equal(cams.render_subset(pos, quat, env_ids, cam_ids), full[env_ids, cam_ids])


def test_max_depth_reports_far_pixels_as_inf():
    cams = DepthCameras(RayCaster(ground()), max_depth=2.0)
    free = DepthCameras(RayCaster(ground()))
    base, quat = np.array([[0, 0, 0.55]]), yaw_quat(np.array([0.0]))
    a, b = cams.render(base, quat), free.render(base, quat)
    near = b <= 2.0
    np.testing.assert_array_equal(a[near], b[near])
    assert np.isinf(a[~near]).all()


def test_render_far_plane_argument_is_the_nearer_of_two():
    base, quat = np.array([[0, 0, 0.55]]), yaw_quat(np.array([0.0]))
    free = DepthCameras(RayCaster(ground())).render(base, quat)
    for cam_far, call_far in ((None, 1.5), (1.5, None), (1.5, 3.0), (3.0, 1.5)):
        img = DepthCameras(RayCaster(ground()), max_depth=cam_far).render(base, quat, max_depth=call_far)
        near = free <= 1.5
        np.testing.assert_array_equal(img[near], free[near])
        assert np.isinf(img[~near]).all()


# ---- noise model -----------------------------------------------------------------------------------------------------

def scene_images(n=4):
    cams = DepthCameras(RayCaster(with_box((1.3, 0.2, 0.3), (0.5, 0.8, 0.6))))
    rng = np.random.default_rng(3)
    return cams.render(np.c_[rng.uniform(-0.3, 0.3, (n, 2)), np.full(n, 0.55)], yaw_quat(rng.uniform(-0.5, 0.5, n)))


def test_clip_range_and_empties():
    cfg = DepthNoiseConfig(**ALL_OFF)
    raw = np.full((1, 1, 32, 48), 1.0, np.float32)
    raw[0, 0, 0, :4] = [np.inf, 0.1, 3.0, -1.0]
    out = DepthNoiseModel(cfg, 1, 1, np.random.default_rng(0)).apply(raw)
    np.testing.assert_array_equal(out[0, 0, 0, :5], [2.0, 2.0, 2.0, 2.0, 1.0])
    # full model on a rendered scene: everything within [min_depth, max_depth], the input untouched
    img = scene_images()
    before = img.copy()
    full = DepthNoiseModel(DepthNoiseConfig(), 4, 4, np.random.default_rng(0)).apply(img)
    np.testing.assert_array_equal(img, before)
    assert full.shape == img.shape and full.dtype == np.float32
    assert full.min() >= 0.15 and full.max() <= 2.0


def hole_masks(frames=60, n=16):
    cfg = DepthNoiseConfig(**{**ALL_OFF, "holes": True, "hole_threshold_range": (1.0, 1.0)})
    model = DepthNoiseModel(cfg, n, 1, np.random.default_rng(0))
    img = np.ones((n, 1, 32, 48), np.float32)
    return np.stack([model.apply(img)[:, 0] == 2.0 for _ in range(frames)])  # (T, n, H, W)


def test_holes_are_correlated_in_time_and_evolve():
    masks = hole_masks()
    p = masks.mean()
    assert 0.05 < p < 0.35  # 1 sigma threshold on unit-variance noise: ~16 % of pixels
    iou_next = (masks[1:] & masks[:-1]).sum() / (masks[1:] | masks[:-1]).sum()
    iou_far = (masks[40:] & masks[:-40]).sum() / (masks[40:] | masks[:-40]).sum()
    chance = p / (2 - p)  # IoU of two independent masks with p
    assert iou_next > 0.8 and iou_next > 4 * chance
    assert iou_far < 0.4  # after 40 frames (2 lattice units of time) the pattern has moved on


def test_blind_spot_columns():
    cfg = DepthNoiseConfig(**{**ALL_OFF, "blind_spot": True})
    model = DepthNoiseModel(cfg, 200, 4, np.random.default_rng(0))
    out = model.apply(np.ones((200, 4, 32, 48), np.float32))
    empty_cols = (out == 2.0).all(axis=2)  # (N, C, W)
    k = empty_cols.sum(-1)
    assert k.min() == 1 and k.max() == 5 and len(np.unique(k)) == 5
    leading = np.argmin(empty_cols, axis=-1)  # first non-empty column == number of empty leading ones
    np.testing.assert_array_equal(leading, k)
    kept = np.arange(48)[None, None, None, :] >= k[..., None, None]  # (N, C, 1, W)
    assert (out[np.broadcast_to(kept, out.shape)] == 1.0).all()
    before = model.blind_cols.copy()
    model.reset(np.arange(100))
    assert (model.blind_cols[:400] != before[:400]).any() and (model.blind_cols[400:] == before[400:]).all()


def test_edge_noise_only_near_depth_edges():
    cfg = DepthNoiseConfig(**{**ALL_OFF, "edge_noise": True, "edge_empty_prob": 0.5, "edge_shuffle_prob": 0.5})
    img = np.full((8, 1, 32, 48), 1.0, np.float32)
    img[:, :, :, 24:] = 1.8  # one vertical depth step between columns 23 and 24
    out = DepthNoiseModel(cfg, 8, 1, np.random.default_rng(0)).apply(img)
    changed = (out != img).any(axis=(0, 1, 2))
    assert changed[21:27].any() and not changed[:21].any() and not changed[27:].any()
    # emptied or swapped with a neighbour, never invented
    assert set(np.unique(out).tolist()) <= set(np.float32([1.0, 1.8, 2.0]).tolist())


def test_blur_reduces_high_frequency_energy_and_matches_real_path():
    cfg = DepthNoiseConfig(**{**ALL_OFF, "blur": True})
    checker = (np.indices((32, 48)).sum(0) % 2).astype(np.float32) + 0.5
    out = DepthNoiseModel(cfg, 1, 1, np.random.default_rng(0)).apply(checker[None, None])[0, 0]

    def hf(x):
        return np.abs(np.fft.fft2(x - x.mean()))[8:-8, 12:-12].sum()

    assert hf(out) < 0.3 * hf(checker)
    np.testing.assert_allclose(process_real(checker, cfg), out, atol=1e-6)  # same size: same kernel, same result


def test_batched_filters_equal_a_per_image_loop():
    import cv2

    from sim.sensors.noise import _per_image

    x = np.random.default_rng(0).uniform(0.2, 2.0, (7, 32, 48)).astype(np.float32)
    filters = [(lambda s: cv2.GaussianBlur(s, (5, 5), 1.3, borderType=cv2.BORDER_REPLICATE), 2),
               (lambda s: cv2.Sobel(s, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE), 1),
               (lambda s: cv2.dilate(s, np.ones((5, 5), np.uint8), borderType=cv2.BORDER_REPLICATE), 2)]
    for fn, radius in filters:
        np.testing.assert_array_equal(_per_image(fn, x, radius), np.stack([fn(im) for im in x]))


def _perlin_reference(field, ids):
    """Perlin noise of the fields straight from the definition: per pixel, the 8 lattice corners around
    (row, column, time), fade-weighted gradient dot products, divided by the exact per-pixel standard deviation."""
    from sim.sensors.perlin import _fade

    ly, lx = field.lattice
    out = np.zeros((len(ids), field.height, field.width))
    for n, f in enumerate(ids):
        g = field.grad[f].astype(np.float64).reshape(2, ly, lx, 3)
        t = field.t[f]
        for y in range(field.height):
            fy = (y + 0.5) / field.cell_px
            iy, oy = int(np.floor(fy)), fy - np.floor(fy)
            for x in range(field.width):
                fx = (x + 0.5) / field.cell_px
                ix, ox = int(np.floor(fx)), fx - np.floor(fx)
                val = var = 0.0
                for dt in (0, 1):
                    for dy in (0, 1):
                        for dx in (0, 1):
                            w = ((_fade(t) if dt else 1 - _fade(t)) * (_fade(oy) if dy else 1 - _fade(oy))
                                 * (_fade(ox) if dx else 1 - _fade(ox)))
                            offset = np.array([ox - dx, oy - dy, t - dt])
                            val += w * g[dt, iy + dy, ix + dx] @ offset
                            var += w * w * (offset @ offset) / 3.0
                out[n, y, x] = val / np.sqrt(var)
    return out


@pytest.mark.parametrize("hw_cell", [((32, 48), 8.0), ((7, 9), 2.5)])
def test_perlin_matches_the_definition(hw_cell):
    from sim.sensors.perlin import PerlinField

    (h, w), cell = hw_cell
    field = PerlinField(6, h, w, cell, np.random.default_rng(4))
    ids = np.array([5, 0, 3])
    for _ in range(3):  # also across a slice boundary: 3 x 0.45 lattice units of time
        np.testing.assert_allclose(field.sample(ids), _perlin_reference(field, ids), atol=2e-5)
        field.advance(ids, 0.45)


def _edge_noise_reference(depth, cfg, rng):
    """The edge step written per pixel list with np.nonzero: the same draws in the same order."""
    from sim.sensors.noise import edge_mask

    b, h, w = np.nonzero(edge_mask(depth, cfg))
    out = depth.copy()
    u = rng.random(len(b))
    empty = u < cfg.edge_empty_prob
    shuffle = (u >= cfg.edge_empty_prob) & (u < cfg.edge_empty_prob + cfg.edge_shuffle_prob)
    r = cfg.edge_shuffle_radius_px
    bs, hs, ws = b[shuffle], h[shuffle], w[shuffle]
    hn = np.clip(hs + rng.integers(-r, r + 1, len(hs)), 0, depth.shape[1] - 1)
    wn = np.clip(ws + rng.integers(-r, r + 1, len(ws)), 0, depth.shape[2] - 1)
    out[bs, hs, ws] = depth[bs, hn, wn]
    out[b[empty], h[empty], w[empty]] = cfg.max_depth
    return out


@pytest.mark.parametrize("radius", [1, 2])
def test_edge_noise_equals_per_pixel_reference(radius):
    from sim.sensors.noise import clip_depth, edge_noise

    cfg = DepthNoiseConfig(edge_shuffle_radius_px=radius)
    img = clip_depth(scene_images().reshape(-1, 32, 48), cfg)
    np.testing.assert_array_equal(edge_noise(img, cfg, np.random.default_rng(9)),
                                  _edge_noise_reference(img, cfg, np.random.default_rng(9)))


def test_same_seed_same_noise():
    img = scene_images()
    a = DepthNoiseModel(DepthNoiseConfig(), 4, 4, np.random.default_rng(7))
    b = DepthNoiseModel(DepthNoiseConfig(), 4, 4, np.random.default_rng(7))
    c = DepthNoiseModel(DepthNoiseConfig(), 4, 4, np.random.default_rng(8))
    for _ in range(3):
        x, y, z = a.apply(img), b.apply(img), c.apply(img)
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(x, z)


def test_flat_subset_input_and_steps():
    img = scene_images()
    model = DepthNoiseModel(DepthNoiseConfig(), 4, 4, np.random.default_rng(0))
    flat = model.apply(img[[1, 3], [0, 2]], env_ids=[1, 3], cam_ids=[0, 2])
    assert flat.shape == (2, 32, 48)
    steps = model.steps(img)
    assert list(steps) == ["raw", "clip", "edge_noise", "holes", "blind_spot", "blur"]
    assert all(v.shape == img.shape for v in steps.values())
    with pytest.raises(ValueError, match="expected"):
        model.apply(img[:2])


def test_config_validation():
    with pytest.raises(ValueError, match="hole_threshold_range"):
        DepthNoiseConfig(hole_threshold_range=(2.0, 1.0))
    with pytest.raises(ValueError, match="odd"):
        DepthNoiseConfig(blur_ksize=4)
    with pytest.raises(ValueError, match="min_depth"):
        DepthNoiseConfig(min_depth=3.0)


def test_process_real_shape_and_range():
    rng = np.random.default_rng(0)
    frame = rng.uniform(0.0, 6.0, (480, 848)).astype(np.float32)
    frame[rng.random(frame.shape) < 0.1] = 0.0  # RealSense: 0 = no data
    cfg = DepthNoiseConfig()
    out = process_real(frame, cfg)
    assert out.shape == (32, 48) and out.dtype == np.float32
    assert out.min() >= 0.15 and out.max() <= 2.0
    np.testing.assert_allclose(process_real(np.full((480, 848), 1.2), cfg), 1.2, atol=1e-6)
    cropped = DepthNoiseConfig(real_crop_px=(1, 1, 4, 4))
    assert process_real(frame, cropped).shape == (32, 48)
    hf, vf = matched_fov_deg(cropped)
    assert hf < 87.0 and vf < 58.0 and matched_fov_deg(cfg) == pytest.approx((87.0, 58.0))
    assert set(cfg.real_params()) >= {"max_depth", "min_depth", "blur_ksize", "blur_sigma", "image_hw", "real_crop_px"}
    with pytest.raises(ValueError, match="one \\(h, w\\) depth frame"):
        process_real(np.zeros((2, 3, 4)), cfg)


def _kernel_or_skip():
    from sim.sensors import noise

    if noise.edge_kernel() is None:
        pytest.skip("no C compiler: the numpy path is the only one")
    return noise


@pytest.mark.parametrize("width", [0, 1, 2, 40])
@pytest.mark.parametrize("shape", [(16, 32, 48), (3, 1, 5), (2, 4, 1)])
def test_clip_edges_kernel_equals_the_numpy_steps(width, shape):
    """The C pass (clip, Sobel mask, dilation, pixel list) against clip_depth + edge_mask, bit for bit."""
    noise = _kernel_or_skip()
    cfg = DepthNoiseConfig(edge_width_px=width)
    rng = np.random.default_rng(3)
    depth = (rng.random(shape) * 2.6).astype(np.float32)
    if shape[0] == 16:  # real camera pictures: ground, box edges and sky
        depth = scene_images().reshape(-1, 32, 48)[:16]
    depth.flat[:4] = (np.nan, np.inf, -np.inf, 0.05)
    x, idx = noise.clip_and_edges(depth, cfg)
    expected = noise.clip_depth(depth, cfg)
    np.testing.assert_array_equal(x, expected)
    np.testing.assert_array_equal(idx, np.flatnonzero(noise.edge_mask(expected, cfg)))
    assert 0 < len(idx) < depth.size or shape[0] != 16


def test_noise_kernel_off_or_unbuildable_gives_the_same_noise(monkeypatch, tmp_path):
    noise = _kernel_or_skip()
    img = scene_images()

    def noisy():
        noise.edge_kernel.cache_clear()
        model = DepthNoiseModel(DepthNoiseConfig(), 4, 4, np.random.default_rng(5))
        return [model.apply(img) for _ in range(3)]

    with_kernel = noisy()
    monkeypatch.setenv("PARKOUR_NOISE_KERNEL", "0")
    assert all(np.array_equal(a, b) for a, b in zip(with_kernel, noisy()))
    monkeypatch.setenv("PARKOUR_NOISE_KERNEL", "1")
    monkeypatch.setenv("PARKOUR_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    with pytest.warns(UserWarning, match="depth noise kernel unavailable"):
        without = noisy()
    assert all(np.array_equal(a, b) for a, b in zip(with_kernel, without)) and list(tmp_path.iterdir()) == []
    noise.edge_kernel.cache_clear()


def test_cli_depth_demo_at_a_spawn_and_in_front_of_a_gap(tmp_path):
    from typer.testing import CliRunner

    from orchestrator.cli import app

    runner = CliRunner()
    pictures = []
    for extra in ([], ["--x", "-0.55"]):  # seed 0's jump gap at 0.1 spans x 0.05-0.20
        out = tmp_path / f"depth{len(pictures)}.png"
        res = runner.invoke(app, ["sim", "depth-demo", "--terrain", "jump", "--difficulty", "0.1", "--out", str(out),
                                  *extra])
        assert res.exit_code == 0, res.output
        pictures.append(out.read_bytes())
    assert pictures[0] != pictures[1] and all(len(p) > 10_000 for p in pictures)
    res = runner.invoke(app, ["sim", "depth-demo", "--terrain", "no_such", "--out", str(tmp_path / "x.png")])
    assert res.exit_code == 1 and "no_such" in res.output and not (tmp_path / "x.png").exists()
