"""ParkourEnv: observation groups, determinism, rsl_rl compatibility, NaN recovery, bad input."""

import numpy as np
import pytest
import torch
from pydantic import ValidationError

from sim.config import EnvConfig
from sim.env import ParkourEnv
from sim.layout import CRITIC_OBS, EXPERT_OBS, STUDENT_OBS, group_shape

ALL_GROUPS = tuple(dict.fromkeys(EXPERT_OBS + CRITIC_OBS + STUDENT_OBS + ("terrain_id",)))


@pytest.fixture(scope="module")
def student_env():
    return ParkourEnv(EnvConfig(num_envs=6, terrains={"walk": 1.0, "climb": 1.0, "tables": 1.0}, num_rows=2,
                                obs_groups=ALL_GROUPS, nthread=1))


def test_every_group_has_its_shape_and_is_finite(student_env):
    env = student_env
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        obs, rew, done, extras = env.step(0.3 * torch.randn(env.num_envs, env.num_actions, generator=gen))
    assert set(obs.keys()) == set(ALL_GROUPS)
    for g in ALL_GROUPS:
        assert tuple(obs[g].shape) == (env.num_envs, *group_shape(g)), g
        assert torch.isfinite(obs[g]).all(), g
    assert rew.shape == (env.num_envs,) and done.dtype == torch.bool
    assert extras["time_outs"].shape == (env.num_envs,)
    assert any(k.startswith("/reward/") for k in extras["log"])
    depth = obs["depth"]
    assert depth.min() >= 0.15 - 1e-6 and depth.max() <= 2.0 + 1e-6
    # terrain_id names each env's terrain column
    ids = obs["terrain_id"][:, 0].long().numpy()
    assert set(ids) <= set(range(len(env.world.terrain_names)))


def test_experts_do_not_pay_for_depth():
    env = ParkourEnv(EnvConfig(num_envs=2, num_rows=1, obs_groups=EXPERT_OBS, nthread=1))
    assert env.depth is None and set(env.get_observations().keys()) == set(EXPERT_OBS)


def test_the_depth_noise_model_is_the_env_configs():
    cfg = EnvConfig(num_envs=2, num_rows=1, obs_groups=STUDENT_OBS, nthread=1,
                    depth_noise={"max_depth": 1.0, "holes": False, "edge_noise": False})
    depth = ParkourEnv(cfg).get_observations()["depth"]
    assert depth.max() <= 1.0 + 1e-6 and (depth > 0.99).any()  # the far plane at 1 m instead of the default 2 m
    with pytest.raises(ValidationError, match="blur_ksize must be odd"):
        EnvConfig(depth_noise={"blur_ksize": 4})


def test_a_camera_pitched_down_sees_nearer_ground():
    def front_lower(**kw) -> torch.Tensor:
        cfg = EnvConfig(num_envs=1, num_rows=1, obs_groups=STUDENT_OBS, nthread=1, noise={"enabled": False},
                        depth_noise={"holes": False, "edge_noise": False, "blind_spot": False}, **kw)
        return ParkourEnv(cfg).get_observations()["depth"][0, 1]

    assert front_lower(camera_pitch_deg={"front_lower": 80.0})[0].mean() < front_lower()[0].mean() - 0.1  # top row
    with pytest.raises(ValueError, match=r"camera_pitch_deg: \['chin'\] are not cameras of anymal_d"):
        ParkourEnv(EnvConfig(num_envs=1, num_rows=1, obs_groups=STUDENT_OBS, camera_pitch_deg={"chin": 10.0}))


def _rollout(seed: int, steps: int = 10) -> list[np.ndarray]:
    env = ParkourEnv(EnvConfig(num_envs=4, terrains={"walk": 1.0, "jump": 1.0}, num_rows=2, seed=seed, nthread=1))
    gen = torch.Generator().manual_seed(1)
    out = [env.get_observations()["proprio"].numpy().copy(), env.world.mesh.vertices.copy()]
    for _ in range(steps):
        obs, rew, _, _ = env.step(0.5 * torch.randn(4, 12, generator=gen))
        out += [obs["proprio"].numpy().copy(), obs["elevation_fine"].numpy().copy(), rew.numpy().copy()]
    return out


def test_same_seed_same_world_and_first_ten_steps():
    a, b, c = _rollout(3), _rollout(3), _rollout(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, c))


def test_rsl_rl_on_policy_runner_runs_two_iterations_unmodified(tmp_path):
    from rsl_rl.runners import OnPolicyRunner

    env = ParkourEnv(EnvConfig(num_envs=8, num_rows=2, nthread=1))
    cfg = {
        "num_steps_per_env": 8, "save_interval": 1, "multi_gpu": None,
        "obs_groups": {"actor": list(EXPERT_OBS), "critic": list(CRITIC_OBS)},
        "algorithm": {"class_name": "PPO", "num_learning_epochs": 1, "num_mini_batches": 2},
        "actor": {"class_name": "MLPModel", "hidden_dims": [32], "distribution_cfg": {
            "class_name": "GaussianDistribution", "init_std": 1.0}},
        "critic": {"class_name": "MLPModel", "hidden_dims": [32]},
    }
    runner = OnPolicyRunner(env, cfg, log_dir=str(tmp_path))
    runner.learn(2)
    assert runner.current_learning_iteration == 1
    assert any(p.name.startswith("model_") for p in tmp_path.iterdir())


def test_nan_state_resets_that_env_only():
    env = ParkourEnv(EnvConfig(num_envs=3, num_rows=1, nthread=1))
    env.step(torch.zeros(3, 12))
    before = env.backend.state().base_pos.clone()
    env.backend._qvel[1, 6] = np.nan  # corrupt one env's joint velocity
    obs, rew, done, extras = env.step(torch.zeros(3, 12))
    assert done.tolist() == [False, True, False]
    assert extras["log"]["/sim/nan_resets"] == 1.0
    assert torch.isfinite(obs["proprio"]).all() and torch.isfinite(rew).all()
    after = env.backend.state().base_pos
    assert torch.allclose(after[[0, 2]], before[[0, 2]], atol=0.05)  # the others kept walking in place


def test_bad_input():
    with pytest.raises(ValidationError, match="difficulty_range"):
        EnvConfig(difficulty_range=(0.0, 1.5))
    with pytest.raises(ValidationError, match="unknown observation groups"):
        EnvConfig(obs_groups=("proprio", "lidar"))
    with pytest.raises(Exception, match="walk"):  # the error lists the available names
        ParkourEnv(EnvConfig(num_envs=1, terrains={"lava": 1.0}, num_rows=1))


def test_exploration_fades_with_success_and_never_returns():
    from sim.config import RewardConfig

    env = ParkourEnv(EnvConfig(num_envs=4, rewards=RewardConfig(exploration_fade_success=0.5), nthread=1))
    env._track_success(np.ones(300, dtype=bool))  # a long run of successes
    assert 0.5 < env.success_mean <= 1.0 and env.shaping_progress == 1.0
    env._track_success(np.zeros(300, dtype=bool))
    assert env.success_mean < 0.5 and env.shaping_progress == 1.0


def test_training_state_round_trip_restores_the_curriculum():
    cfg = EnvConfig(num_envs=6, num_rows=4, nthread=1)
    env = ParkourEnv(cfg)
    env.curriculum.set_rows(np.array([0, 1, 2, 3, 3, 2]))
    env.success_mean, env.shaping_progress = 0.3, 0.4
    fresh = ParkourEnv(cfg)
    fresh.load_training_state(env.training_state())
    assert fresh.curriculum.rows.tolist() == [0, 1, 2, 3, 3, 2]
    assert (fresh.success_mean, fresh.shaping_progress) == (0.3, 0.4)


def test_desynchronize_spreads_the_episode_phases():
    env = ParkourEnv(EnvConfig(num_envs=32, nthread=1))
    env.desynchronize()
    start, limit = env.episode_length_buf.numpy(), env.time_limit.numpy()
    assert (start < limit).all() and len(np.unique(start)) > 16
    assert np.allclose(env.get_observations()["command"][:, -1].numpy(),
                       np.maximum((limit - start) * env.dt - env.cfg.episode_margin_s, 0), atol=1e-5)
