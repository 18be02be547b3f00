"""The depth cameras and scan on the physics' device (the GPU path), run on the CPU against the host path.

The Perlin field and the noise model's state need no Warp. The stream and the env need Warp's ray caster (the gpu
extra; marked `warp`, run by `.ci/run`): on Warp's CPU device with CPU tensors they run the code a GPU runs.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sim.config import DepthNoiseConfig, EnvConfig
from sim.sensors.noise import DepthNoiseModel
from sim.sensors.noise_torch import DeviceDepthNoise
from sim.sensors.perlin import PerlinField
from sim.sensors.perlin_torch import TorchPerlinField

warp = pytest.mark.warp
DETERMINISTIC = DepthNoiseConfig(edge_noise=False, holes=False)  # clip, blind spot, blur: no per-frame draws


def _need_warp():
    pytest.importorskip("mujoco_warp", reason="the gpu extra: pip install -e '.[gpu]'")


def test_the_perlin_field_on_the_device_is_the_numpy_field():
    ref = PerlinField(6, 32, 48, 8.0, np.random.default_rng(0))
    dev = TorchPerlinField(6, 32, 48, 8.0, torch.Generator().manual_seed(0))
    ids = torch.arange(6)
    dev.reset(ids, torch.from_numpy(ref.grad), torch.from_numpy(ref.t))
    for _ in range(3):
        torch.testing.assert_close(dev.sample(ids), torch.from_numpy(ref.sample(np.arange(6))), rtol=1e-4, atol=1e-4)
        before = dev.grad[:, 1].clone()
        ref.advance(np.arange(6), 0.45)
        dev.advance(ids, 0.45)
        np.testing.assert_allclose(dev.t.numpy(), ref.t, rtol=0, atol=1e-12)
        crossed = torch.from_numpy(ref.t < 0.45)  # these drew a new slice: the old second slice came first
        assert torch.equal(dev.grad[crossed, 0], before[crossed])
        # only the slices a crossing drew differ (numpy and torch draw them from their own generators)
        assert torch.equal(dev.grad[~crossed], torch.from_numpy(ref.grad)[~crossed])
        assert crossed.any() and not torch.equal(dev.grad[crossed, 1], torch.from_numpy(ref.grad)[crossed, 1])
        dev.grad.copy_(torch.from_numpy(ref.grad))  # the same state again for the next sample


def test_the_device_noise_draws_its_reset_state_as_the_numpy_model_does():
    cfg = DepthNoiseConfig()
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    ref = DepthNoiseModel(cfg, 4, 2, a)
    dev = DeviceDepthNoise(cfg, 4, 2, b, torch.Generator().manual_seed(1))
    ref.reset(np.array([1, 3]))
    dev.reset(np.array([1, 3]))
    assert a.bit_generator.state == b.bit_generator.state  # the same draws from the env's generator, in order
    np.testing.assert_array_equal(dev.hole_threshold.numpy(), ref.hole_threshold)
    np.testing.assert_array_equal(dev.blind_cols.numpy(), ref.blind_cols)
    np.testing.assert_array_equal(dev.perlin.grad.numpy(), ref.perlin.grad)


def test_the_device_noise_applies_the_numpy_models_steps():
    rng = np.random.default_rng(2)
    frames = rng.uniform(0.05, 3.0, (8, 32, 48)).astype(np.float32)
    frames[:, 10:14, 20:30] = np.inf  # a missing patch
    for cfg in (DETERMINISTIC, DepthNoiseConfig(edge_noise=False)):
        ref = DepthNoiseModel(cfg, 4, 2, np.random.default_rng(9))
        dev = DeviceDepthNoise(cfg, 4, 2, np.random.default_rng(9), torch.Generator().manual_seed(0))
        env_ids, cam_ids = np.repeat(np.arange(4), 2), np.tile(np.arange(2), 4)
        want = ref.apply(frames, env_ids=env_ids, cam_ids=cam_ids)
        got = dev.apply(torch.from_numpy(frames), torch.from_numpy(env_ids * 2 + cam_ids)).numpy()
        close = np.isclose(got, want, rtol=0, atol=1e-5)
        # a Perlin value within float32 rounding of its threshold may fall either side: a few pixels at most
        assert close.mean() > 0.999, (cfg.holes, close.mean())
        assert got.min() >= cfg.min_depth and got.max() <= cfg.max_depth


def _caster():
    from sim.sensors.warp_raycast import WarpRayCaster
    from sim.world import World, WorldConfig

    world = World.build(WorldConfig(terrains={"tables": 1.0}, num_rows=1, num_cols=1, seed=0),
                        np.random.default_rng(0))
    return world, WarpRayCaster(world.mesh, device="cpu")


@warp
def test_the_device_stream_is_the_host_stream():
    """Same caster, same seed, a noise model without per-frame draws: the same frames, delivered at the same steps,
    and the env's generator left in the same state."""
    _need_warp()
    from sim.robot import ANYMAL_D_MOUNTS
    from sim.sensors.depth import DepthCameras
    from sim.sensors.stream import DepthStream
    from sim.sensors.stream_torch import DeviceDepthStream

    world, caster = _caster()
    n, c = 5, len(ANYMAL_D_MOUNTS)
    cams = DepthCameras(caster, ANYMAL_D_MOUNTS)
    a, b = np.random.default_rng(4), np.random.default_rng(4)
    host = DepthStream(cams, DepthNoiseModel(DETERMINISTIC, n, c, a), n, rng=a, delay_range_s=(0.0, 0.05))
    dev = DeviceDepthStream(cams, DeviceDepthNoise(DETERMINISTIC, n, c, b, torch.Generator().manual_seed(0)), n,
                            "cpu", rng=b, delay_range_s=(0.0, 0.05))
    moves = np.random.default_rng(1)
    centre = world.mesh.bounds.mean(0)
    pos = centre + np.c_[moves.uniform(-1, 1, (n, 2)), np.full(n, 0.6)]
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    np.testing.assert_allclose(dev.reset(np.arange(n), pos, quat).numpy(), host.reset(np.arange(n), pos, quat),
                               rtol=0, atol=1e-5)
    for step in range(40):
        pos[:, 0] += 0.02
        yaw = 0.01 * step
        quat[:] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        want, want_changed = host.step(pos, quat)
        got, got_changed = dev.step(torch.from_numpy(pos), torch.from_numpy(quat))
        assert np.array_equal(got_changed.numpy(), want_changed), step
        np.testing.assert_allclose(got.numpy(), want, rtol=0, atol=1e-5)
        if step % 13 == 12:  # some envs reset mid-stream
            ids = np.array([0, 3])
            host.reset(ids, pos, quat)
            dev.reset(ids, pos, quat)
    assert dev.renders == host.renders > n * c
    assert a.bit_generator.state == b.bit_generator.state


@warp
def test_an_env_with_its_sensors_on_the_device_sees_what_the_host_sees():
    """The env's device path on the CPU (the code a GPU runs): the same episodes as the host path; depth and scan
    from Warp's rays instead of Embree's; the observation noise from the device's generator, within its widths."""
    _need_warp()
    from sim.env import ParkourEnv
    from sim.layout import PROPRIO, STUDENT_OBS
    from sim.observations import _noise_widths

    class DeviceSensorsEnv(ParkourEnv):
        def _on_device(self) -> bool:
            return True

    cfg = EnvConfig(num_envs=3, num_rows=1, terrains={"climb": 1.0}, difficulty_range=(0.8, 0.8), nthread=1, seed=2,
                    obs_groups=STUDENT_OBS + ("scan", "elevation_fine"),
                    depth_noise={"edge_noise": False, "holes": False})
    host, dev = ParkourEnv(cfg), DeviceSensorsEnv(cfg)
    assert type(dev.depth).__name__ == "DeviceDepthStream" and type(host.depth).__name__ == "DepthStream"
    width = torch.from_numpy(_noise_widths(cfg.noise))
    actions = torch.zeros(3, host.num_actions)
    for _ in range(30):
        h_obs, h_rew, h_done, _ = host.step(actions)
        d_obs, d_rew, d_done, _ = dev.step(actions)
        assert torch.equal(h_rew, d_rew) and torch.equal(h_done, d_done)
        assert torch.equal(host.target_pos, dev.target_pos)  # the env's generator stays in step: the same tasks
        gap = (h_obs["proprio"] - d_obs["proprio"]).abs()
        assert (gap <= 2 * width + 1e-6).all() and gap[:, PROPRIO.slice("joint_pos")].max() > 0  # other samples
        assert (h_obs["elevation_fine"] - d_obs["elevation_fine"]).abs().max() <= 2 * cfg.noise.elevation + 1e-6
        # Warp's rays against Embree's: equal but where a ray grazes an edge
        assert (h_obs["depth"] - d_obs["depth"]).abs().gt(1e-3).float().mean() < 0.01
        assert (h_obs["scan"] - d_obs["scan"]).abs().gt(1e-3).float().mean() < 0.05
    assert dev.depth.renders == host.depth.renders
    assert h_obs["scan"].min() < 3.0 and h_obs["depth"].std() > 0.1  # the box ahead is in both sensors' view
