"""Robot model: it stands, its spec is general, its actuators obey the limits."""

import mujoco
import numpy as np
import pytest
from mujoco.batch import Batch

from sim.backend import BatchBackend
from sim.math import yaw_quat
from sim.model import build_model
from sim.robot import RobotSpec, anymal_d


def _stand(spec: RobotSpec, seconds: float, num_envs: int = 2) -> BatchBackend:
    model, index = build_model(spec)
    backend = BatchBackend(model, index, spec, num_envs, nthread=1)
    ids = np.arange(num_envs)
    base = np.tile([0.0, 0.0, spec.nominal_base_height + 0.02], (num_envs, 1))
    backend.reset(ids, base, yaw_quat(np.zeros(num_envs)), np.tile(spec.default_pose(), (num_envs, 1)))
    backend.set_targets(np.tile(spec.default_pose(), (num_envs, 1)))
    for _ in range(int(seconds / 0.02)):
        backend.step(4)
    return backend


def test_anymal_stands_five_seconds_at_nominal_height():
    spec = anymal_d()
    state = _stand(spec, 5.0).state().numpy()
    assert np.all(np.abs(state.base_pos[:, 2] - spec.nominal_base_height) < 0.05)
    assert np.all(np.abs(state.base_pos[:, :2]) < 0.05)  # did not walk off
    # four feet carry the weight (51.5 kg), no knee touches the ground
    assert np.allclose(state.foot_force.sum(1), 51.5 * 9.81, rtol=0.05)
    assert not state.collision.any()


def test_anymal_numbers():
    spec = anymal_d()
    model, _ = build_model(spec)
    assert model.nu == 12 and model.nq == 19
    assert model.body_subtreemass[model.body("base").id] == pytest.approx(51.5)
    assert np.allclose(model.actuator_forcerange, [[-80.0, 80.0]] * 12)
    lf, rf = model.joint("LF_HAA").range, model.joint("RF_HAA").range
    assert lf == pytest.approx([-0.785, 0.611]) and rf == pytest.approx([-0.611, 0.785])
    assert spec.default_pose()[:3] == pytest.approx([0.0, 0.4, -0.8])
    assert spec.default_pose()[6:9] == pytest.approx([0.0, -0.4, 0.8])
    assert len(spec.cameras) == 4


def test_torque_is_clipped_at_the_effort_limit():
    spec = anymal_d()
    backend = _stand(spec, 0.2, num_envs=1)
    far = spec.default_pose() + 3.0  # a target the PD cannot reach without saturating
    backend.set_targets(far[None])
    backend.step(1)
    state = backend.state().numpy()
    assert np.all(np.abs(state.torque) <= spec.effort_limit + 1e-6)
    assert np.any(np.abs(state.torque_desired) > spec.effort_limit)


def test_another_mjcf_robot_works_without_code_changes():
    """A two-legged toy with other joint names and a pattern-keyed default pose."""
    xml = """<mujoco><worldbody><body name="torso" pos="0 0 0.5"><freejoint/>
      <geom type="box" size="0.2 0.1 0.05" mass="5"/>
      <body name="leg_a" pos="0.1 0 0"><joint name="hip_a" axis="0 1 0"/>
        <geom name="shin_a" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.02"/>
        <geom name="toe_a" type="sphere" pos="0 0 -0.33" size="0.03"/></body>
      <body name="leg_b" pos="-0.1 0 0"><joint name="hip_b" axis="0 1 0"/>
        <geom name="shin_b" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.02"/>
        <geom name="toe_b" type="sphere" pos="0 0 -0.33" size="0.03"/></body>
    </body></worldbody></mujoco>"""
    spec = RobotSpec(name="toy", mjcf=xml, base_body="torso", joint_names=("hip_a", "hip_b"),
                     foot_geoms=("toe_a", "toe_b"), collision_geoms=("shin_a", "shin_b"),
                     default_joint_pos={"hip_*": 0.1}, stiffness=20.0, damping=1.0, effort_limit=10.0,
                     nominal_base_height=0.36)
    model, index = build_model(spec)
    assert model.nu == 2 and index.foot_force.shape == (2, 4)
    assert np.allclose(spec.default_pose(), [0.1, 0.1])
    with pytest.raises(ValueError, match="no pattern matching joint"):
        RobotSpec(**{**spec.model_dump(), "default_joint_pos": {"knee": 0.0}})
