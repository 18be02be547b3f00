"""Physics options for a faster step: leg collision geometry and the solver, each leaving the default model as it was."""

import mujoco
import numpy as np
import pytest

from sim.model import Solver, build_model
from sim.robot import anymal_d


def _contact_geoms(leg_capsules: bool) -> set[str]:
    """Geoms that touch the ground while the robot, dropped on its side with straight legs, comes to rest."""
    model, _ = build_model(anymal_d(leg_capsules=leg_capsules))
    data = mujoco.MjData(model)
    data.qpos[2] = 0.2
    data.qpos[3:7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]  # 90 deg about x: on its side
    data.qpos[7:] = 0.0  # legs straight, sideways along the ground
    touched = set()
    for _ in range(400):
        mujoco.mj_step(model, data)
        touched |= {model.geom(int(g)).name for c in data.contact[:data.ncon] for g in (c.geom1, c.geom2)}
    return touched - {"terrain_plane"}


def test_without_leg_capsules_only_feet_knees_and_base_touch_the_ground():
    with_capsules, without = _contact_geoms(True), _contact_geoms(False)
    assert any(g.endswith(("_thigh", "_shank")) for g in with_capsules)
    assert without and all(g.endswith(("_foot", "_knee")) or g == "base" for g in without)
    spec = anymal_d(leg_capsules=False)
    assert all(g.endswith("_knee") for g in spec.collision_geoms)  # no touch sensor on a geom that cannot touch


def test_solver_options_reach_the_model_and_the_default_is_todays():
    default, _ = build_model(anymal_d())
    assert (default.opt.cone, default.opt.iterations, default.opt.ls_iterations, default.opt.tolerance) == (
        mujoco.mjtCone.mjCONE_PYRAMIDAL, 100, 50, 1e-8)
    assert default.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    other, _ = build_model(anymal_d(), solver=Solver(cone="elliptic", iterations=4, ls_iterations=6, tolerance=1e-6))
    assert (other.opt.cone, other.opt.iterations, other.opt.ls_iterations) == (mujoco.mjtCone.mjCONE_ELLIPTIC, 4, 6)
    assert other.opt.tolerance == pytest.approx(1e-6)
    robot = [g for g in range(default.ngeom) if default.geom_bodyid[g] != 0]
    assert all(default.geom_contype[g] == 1 and default.geom_conaffinity[g] == 0 for g in robot)


@pytest.mark.parametrize("given, kept", [(None, "PASSIVE"), ("ACTIVE", "ACTIVE")])
def test_the_cli_lets_idle_openmp_threads_sleep_unless_told_otherwise(given, kept):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"} | ({"OMP_WAIT_POLICY": given} if given else {})
    out = subprocess.run([sys.executable, "-c", "import os, orchestrator.cli; print(os.environ['OMP_WAIT_POLICY'])"],
                         env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == kept


def test_a_stage_steps_its_physics_on_its_own_threads():
    """Stages side by side share the cores: MuJoCo's threads follow the stage's `threads:` unless env.nthread is set."""
    from types import SimpleNamespace

    from sim.config import EnvConfig
    from stages.training import stage_threads

    ctx = SimpleNamespace(num_threads=3)
    assert stage_threads(EnvConfig(terrains={"walk": 1.0}), ctx).nthread == 3
    assert stage_threads(EnvConfig(terrains={"walk": 1.0}, nthread=1), ctx).nthread == 1
    assert stage_threads(EnvConfig(terrains={"walk": 1.0}), SimpleNamespace()).nthread == 0


def test_env_leg_capsules_reaches_the_robot_and_the_bench_yardstick_keeps_todays_model():
    from sim.config import EnvConfig
    from sim.env import ParkourEnv
    from stages.expert.bench import Yardstick

    def colliding(model: mujoco.MjModel) -> set[str]:
        return {model.geom(g).name for g in range(model.ngeom) if model.geom_contype[g] and model.geom_bodyid[g]}

    env = ParkourEnv(EnvConfig(num_envs=2, terrains={"walk": 1.0}, num_rows=1, leg_capsules=False, nthread=1))
    assert not any(g.endswith(("_thigh", "_shank")) for g in colliding(env.backend.model))
    assert all(g.endswith("_knee") for g in env.robot.collision_geoms)
    yardstick = Yardstick(env, nthread=1)
    assert any(g.endswith(("_thigh", "_shank")) for g in colliding(yardstick.batch.model))
    assert yardstick.time(2)[0] > 0
    with pytest.raises(ValueError, match="leg_capsules"):  # another robot's collision model is its own
        ParkourEnv(env.cfg, robot=anymal_d())
