"""The MuJoCo Warp backend on Warp's CPU device against `mujoco.batch` and Embree, and the backend choice.

Tests marked `warp` need the gpu extra (`pip install -e '.[gpu]'`); `.ci/run` runs them with `pytest -m warp`. The
first run compiles Warp's CPU kernels for this model (minutes) into ~/.cache/warp; later runs load them. One small
world (walk, one row) for every test, so one compiled set of kernels serves them all.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.backend import BackendError, resolve_backend
from sim.config import EnvConfig

WARP_ENV = {"num_rows": 1, "backend": "warp", "device": "cpu"}
warp = pytest.mark.warp


def _need_warp():
    pytest.importorskip("mujoco_warp", reason="the gpu extra: pip install -e '.[gpu]'")


# --- the backend choice (no Warp needed) ---

def test_config_names_backend_and_device():
    with pytest.raises(ValueError, match="backend"):
        EnvConfig(backend="gpu")
    with pytest.raises(ValueError, match="device"):
        EnvConfig(device="tpu")
    assert (EnvConfig().backend, EnvConfig().device) == ("batch", "cpu")
    with pytest.raises(BackendError, match="env.device: cuda needs env.backend: warp"):
        resolve_backend("batch", "cuda")
    assert resolve_backend("warp", "cpu") == ("warp", "cpu")


def test_warp_without_the_extra_names_it(monkeypatch):
    from sim.backend_warp import import_warp

    monkeypatch.setitem(sys.modules, "mujoco_warp", None)  # what an install without the extra imports
    with pytest.raises(BackendError, match=r"pip install -e '\.\[gpu\]'") as err:
        import_warp()
    assert "\n" not in str(err.value)
    said = []
    assert resolve_backend("batch", "auto", say=said.append) == ("batch", "cpu")  # auto falls back, saying so
    assert "CPU" in said[0]


def test_content_key_covers_backend_and_device():
    from orchestrator.keys import content_key
    from stages.expert.config import ExpertConfig

    envs = ({}, {"backend": "warp"}, {"backend": "warp", "device": "cuda"})
    assert len({content_key("expert", ExpertConfig(env=env), {}) for env in envs}) == 3


# --- the backend itself ---

@pytest.fixture(scope="module")
def comparison():
    _need_warp()
    from sim.backend_compare import compare_backends

    return compare_backends(num_envs=4, steps=50, seed=0)


@warp
def test_trajectories_agree_with_mujoco_batch(comparison):
    # 25 policy steps holding the stand, 25 with N(0, 0.15) rad targets, per-env friction, mass and motor strength
    assert comparison["max_base_pos_err_m"] < 0.02, comparison
    assert comparison["max_joint_pos_err_rad"] < 0.05, comparison
    assert comparison["parted_at_step"] is None and comparison["nan_resets"] == 0


@warp
def test_bvh_rays_see_what_embree_sees(comparison):
    assert comparison["elevation_max_err_m"] < 0.01, comparison
    assert comparison["elevation_raster_max_err_m"] < 0.01, comparison  # and what the env's raster map says
    assert comparison["depth_mean_abs_err_m"] < 0.02, comparison


@pytest.fixture(scope="module")
def warp_env():
    _need_warp()
    from sim.env import ParkourEnv

    return ParkourEnv(EnvConfig(num_envs=4, seed=3, **WARP_ENV))


@warp
def test_randomisation_is_per_world(warp_env):
    b = warp_env.backend
    friction = b._view(b.m.geom_friction)[:, -1, 0]  # the last geom is the robot's
    mass = b._view(b.m.body_mass)[:, b.index.base_body]
    assert len(set(np.round(friction, 5))) == 4 and len(set(np.round(mass, 4))) == 4
    # set_const derived each world's subtree mass from its own base mass
    subtree = b._view(b.m.body_subtreemass)[:, 1]
    np.testing.assert_allclose(subtree - mass, subtree[0] - mass[0], atol=1e-3)
    gain = b._view(b.m.actuator_gainprm)[:, 0, 0]
    np.testing.assert_allclose(gain, b._kp[:, 0], rtol=1e-6)


@warp
def test_env_steps_pushes_and_resets_a_diverged_world(warp_env):
    import torch

    from sim.backend_warp import WarpBackend

    env = warp_env
    assert isinstance(env.backend, WarpBackend) and (env.backend_name, env.sim_device) == ("warp", "cpu")
    env.reset()
    obs, rew, done, _ = env.step(torch.zeros(4, 12))
    assert all(torch.isfinite(v).all() for v in obs.values()) and torch.isfinite(rew).all()
    before = env.backend.state().numpy().lin_vel_w[:, :2]
    env.backend.apply_push(np.array([2]), np.array([[0.5, -0.5]]))
    np.testing.assert_allclose(env.backend.state().numpy().lin_vel_w[2, :2] - before[2], [0.5, -0.5], atol=1e-5)
    env.backend._qvel[1, 6] = np.nan  # a diverged world: NaN in one joint velocity
    obs, rew, done, extras = env.step(torch.zeros(4, 12))
    assert done[1] and extras["log"]["/sim/nan_resets"] >= 1 and rew[1] == 0
    assert env.backend.state().joint_vel.isfinite().all()  # reset, and the others untouched by it
    assert not env.backend.nan_resets[[0, 2, 3]].any()


@warp
def test_overflowing_contact_buffers_are_named(warp_env):
    from sim.backend_warp import WarpBackend

    env = warp_env
    small = WarpBackend(env.backend.model, env.backend.index, env.robot, 2, nconmax=1, njmax=4)
    small.reset(np.arange(2), np.array([[4.0, 4.0, 0.6]] * 2), np.array([[1.0, 0, 0, 0]] * 2),
                np.tile(env.robot.default_pose(), (2, 1)))
    with pytest.raises(BackendError, match=r"(NEFC|NARROWPHASE).*overflow.*nconmax=1, njmax=4"):
        for _ in range(10):
            small.step(4)


@warp
@pytest.mark.usefixtures("one_torch_thread")
def test_expert_distill_finetune_evaluate_on_warp(tmp_path):
    from test_stage_distill import TINY_STUDENT

    from orchestrator.context import WorkerContext
    from stages.base import InputArtifact
    from stages.distill.config import DistillConfig
    from stages.distill.stage import DistillStage
    from stages.evaluate.config import EvaluateConfig
    from stages.evaluate.stage import EvaluateStage
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage
    from stages.finetune.config import FinetuneConfig
    from stages.finetune.stage import FinetuneStage

    _need_warp()
    tiny = {"actor_hidden_dims": [16], "critic_hidden_dims": [16], "num_mini_batches": 1, "num_learning_epochs": 1}
    ctx = lambda name, inputs: WorkerContext(Path(tmp_path) / name, inputs, 1)  # noqa: E731
    expert = ExpertStage(ExpertConfig(terrains={"walk": 1.0}, num_envs=4, iterations=2, eval_episodes=0, env=WARP_ENV,
                                      ppo={"num_steps_per_env": 4, **tiny})).run(ctx("expert", {}))
    recorded = json.loads((Path(expert.path) / "config.json").read_text())["stage"]["env"]
    assert (recorded["backend"], recorded["device"]) == ("warp", "cpu")
    experts = [InputArtifact("expert_walk", 1, "expert", expert.path, ("walk",))]
    student = DistillStage(DistillConfig(num_envs=4, iterations=2, env=WARP_ENV, student=TINY_STUDENT,
                                         distill={"num_steps_per_env": 4, "gradient_length": 4})
                           ).run(ctx("distill", {"experts": experts}))
    start = InputArtifact("foundation", 1, "foundation", student.path, student.terrains)
    tuned = FinetuneStage(FinetuneConfig(terrains={"walk": 1.0}, num_envs=4, critic_warmup_iterations=1, iterations=2,
                                         init_std=0.3, env=WARP_ENV,
                                         ppo={"num_steps_per_env": 4, "num_mini_batches": 1,
                                              "critic_hidden_dims": [16]})).run(ctx("finetune", {"start": start}))
    policies = [InputArtifact("finetune", 1, "finetuned", tuned.path, tuned.terrains)]
    out = EvaluateStage(EvaluateConfig(terrains=["walk"], episodes=2, num_envs=2,
                                       env={"backend": "warp", "device": "cpu"})).run(ctx("eval", {"policies": policies}))
    assert 0.0 <= out.metrics["success/finetune/walk"] <= 1.0
