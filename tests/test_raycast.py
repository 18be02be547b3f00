"""The ray caster: distances, ranges and threads on plain meshes; the packet kernel against embreex's single rays."""

import numpy as np
import pytest
import trimesh

from sim.math import quat_to_mat, yaw_quat
from sim.sensors.depth import DepthCameras
from sim.sensors.raycast import RayCaster
from test_depth import ground


# ---- ray caster ------------------------------------------------------------------------------------------------------

def test_raycaster_distances_misses_and_range_limit():
    caster = RayCaster(ground())
    o = np.array([[0, 0, 2.0], [0, 0, 2.0], [5, 5, 1.0]])
    d = np.array([[0, 0, -1.0], [0, 0, 1.0], [0.6, 0, -0.8]])
    r = caster.cast(o, d)
    assert r.dtype == np.float32
    np.testing.assert_allclose(r[[0, 2]], [2.0, 1.25], atol=1e-5)
    assert np.isinf(r[1])
    r = caster.cast(o, d, max_dist=1.5)
    assert np.isinf(r[0]) and r[2] == pytest.approx(1.25, abs=1e-5)


def test_raycaster_threads_give_identical_results_far_from_origin():
    mesh = ground(10.0)
    mesh.apply_translation((1000.0, -2000.0, 0))  # float32 precision is kept by centring the scene
    rng = np.random.default_rng(0)
    o = np.c_[rng.uniform(996, 1004, (20000, 1)), rng.uniform(-2004, -1996, (20000, 1)), np.full((20000, 1), 1.0)]
    d = np.c_[rng.normal(0, 0.3, (20000, 2)), -np.ones((20000, 1))]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    one, two = RayCaster(mesh, num_threads=1).cast(o, d), RayCaster(mesh, num_threads=2).cast(o, d)
    np.testing.assert_array_equal(one, two)
    hit = np.isfinite(one)
    np.testing.assert_allclose(one[hit], (1.0 / -d[hit, 2]), rtol=1e-5)


def test_cast_bundles_threads_and_far_plane_per_pixel():
    caster1, caster2 = RayCaster(ground(), num_threads=1), RayCaster(ground(), num_threads=2)
    rng = np.random.default_rng(2)
    k, p = 12, 1536  # > 2 chunks of rays: the threaded path runs
    origins = np.c_[rng.uniform(-5, 5, (k, 2)), np.full((k, 1), 1.0)]
    dirs = rng.normal(0, 0.5, (k, p, 3))
    dirs[..., 2] = -np.abs(dirs[..., 2]) - 0.2
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    far = rng.uniform(1.0, 3.0, p).astype(np.float32)  # one bound per ray of a bundle
    one, two = caster1.cast_bundles(origins, dirs, far), caster2.cast_bundles(origins, dirs, far)
    np.testing.assert_array_equal(one, two)
    flat = caster1.cast(np.repeat(origins, p, axis=0), dirs.reshape(-1, 3), np.tile(far, k)).reshape(k, p)
    np.testing.assert_array_equal(one, flat)
    free = caster2.cast_bundles(origins, dirs)
    near = free < far
    assert near.any() and (~near).any()
    np.testing.assert_array_equal(one[near], free[near])
    assert np.isinf(one[~near]).all()


def test_raycaster_rejects_bad_mesh():
    with pytest.raises(ValueError, match="face"):
        RayCaster(trimesh.Trimesh(vertices=np.zeros((3, 3)), faces=np.zeros((0, 3), dtype=int)))


# ---- ray packets ----------------------------------------------------------------------------------------------------

def test_packets_match_single_rays_on_a_world_mesh():
    """The packet kernel against embreex's robust single rays on camera rays over real terrain tiles."""
    from sim.world import World, WorldConfig

    world = World.build(WorldConfig(terrains={"walk": 1.0, "stepping_stones": 1.0}, num_rows=2, num_cols=2, seed=0))
    packed, single = RayCaster(world.mesh), RayCaster(world.mesh, packets=False)
    if not packed.uses_packets:
        pytest.skip("ray packets unavailable here (no C compiler): the single-ray path is the one in use")
    assert not single.uses_packets
    rng = np.random.default_rng(0)
    lo, hi = world.mesh.bounds
    base = np.c_[rng.uniform(lo[0] + 1, hi[0] - 1, 64), rng.uniform(lo[1] + 1, hi[1] - 1, 64), np.full(64, 0.6)]
    quat = yaw_quat(rng.uniform(-np.pi, np.pi, 64))
    a = DepthCameras(packed, max_depth=2.0).render(base, quat)
    b = DepthCameras(single, max_depth=2.0).render(base, quat)
    differ = np.isfinite(a) != np.isfinite(b)
    assert np.isfinite(b).mean() > 0.3 and differ.mean() < 1e-4  # a ray in ~10^6 slips through an edge
    both = np.isfinite(a) & np.isfinite(b)
    assert np.quantile(np.abs(a[both] - b[both]), 0.9999) < 1e-4
    # the kernel's own rotation against directions rotated beforehand (numpy), both as packets
    cams = DepthCameras(packed)
    rot, cam = quat_to_mat(quat), np.arange(64) % 4
    world_dirs = np.matmul(cams.dirs_base[cam], rot.astype(np.float32).transpose(0, 2, 1))
    inside = packed.cast_cameras(base, rot, cams.dirs_base, cam, 3.0)
    outside = packed.cast_bundles(base, world_dirs, 3.0)
    assert (np.isfinite(inside) != np.isfinite(outside)).mean() < 1e-4
    both = np.isfinite(inside) & np.isfinite(outside)
    np.testing.assert_allclose(inside[both], outside[both], atol=1e-4)


def test_packets_off_or_unbuildable_fall_back_to_single_rays(monkeypatch, tmp_path):
    from sim.sensors import packets

    monkeypatch.setenv("PARKOUR_RAY_PACKETS", "0")
    packets.load.cache_clear()
    assert not RayCaster(ground()).uses_packets
    monkeypatch.setenv("PARKOUR_RAY_PACKETS", "1")
    monkeypatch.setenv("PARKOUR_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    packets.load.cache_clear()
    with pytest.warns(UserWarning, match="ray packets unavailable"):
        caster = RayCaster(ground())
    assert not caster.uses_packets and list(tmp_path.iterdir()) == []  # nothing half-built left behind
    r = caster.cast(np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.0, -1.0]]))
    assert r[0] == pytest.approx(2.0)
    packets.load.cache_clear()
