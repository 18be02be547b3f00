"""Each Table-2 reward term against a hand-computed case. The terms run on tensors; the cases are written in numpy
and the results read back as numpy."""

import numpy as np
import pytest
import torch

from sim import rewards as reward_module
from sim.backend import State
from sim.config import PAPER_REWARDS, RewardConfig


def _t(v):
    return torch.as_tensor(v) if isinstance(v, np.ndarray) else v


def _np(v):
    if isinstance(v, torch.Tensor):
        return v.numpy()
    if isinstance(v, tuple):
        return tuple(_np(x) for x in v)
    return {k: _np(x) for k, x in v.items()} if isinstance(v, dict) else v


class _NumpyResults:
    """`sim.rewards` with each function's tensors returned as numpy arrays."""

    def __getattr__(self, name):
        f = getattr(reward_module, name)
        return (lambda *a, **k: _np(f(*a, **k))) if callable(f) and not isinstance(f, type) else f


rewards = _NumpyResults()


def _state(**overrides) -> State:
    n = 1
    base = dict(
        base_pos=np.array([[1.0, 2.0, 0.5]]), base_quat=np.array([[1.0, 0, 0, 0]]), rot=np.eye(3)[None],
        lin_vel_b=np.zeros((n, 3)), ang_vel_b=np.zeros((n, 3)), lin_vel_w=np.zeros((n, 3)),
        gravity_b=np.array([[0, 0, -1.0]]), joint_pos=np.zeros((n, 12)), joint_vel=np.zeros((n, 12)),
        torque=np.zeros((n, 12)), torque_desired=np.zeros((n, 12)), foot_force=np.zeros((n, 4)),
        foot_vel=np.zeros((n, 4, 3)), collision=np.zeros(n, dtype=bool))
    base.update(overrides)
    return State(**{k: _t(v) for k, v in base.items()})


def _inputs(state=None, prev=None, **overrides) -> reward_module.RewardInputs:
    base = dict(
        state=state or _state(), prev=prev or _state(), targets=np.zeros((1, 12)), prev_targets=np.zeros((1, 12)),
        target_pos=np.array([[1.0, 3.0, 0.5]]), target_heading=np.array([0.0]), heading=np.array([0.0]),
        time_left=np.array([0.5]), at_target=np.array([False]), terminated=np.array([False]), dt=0.02,
        default_pose=np.zeros(12), velocity_limit=8.5, effort_limit=80.0, cfg=RewardConfig())
    base.update(overrides)
    return reward_module.RewardInputs(**{k: _t(v) for k, v in base.items()})


def test_every_table2_term_exists_with_its_paper_weight():
    assert set(rewards.TERMS) == set(PAPER_REWARDS)
    cfg = RewardConfig()
    assert cfg.weights["track_position"] == 10 and cfg.weights["termination"] == -2e3
    assert cfg.weights["feet_force"] == -1e-5 and cfg.weights["dont_wait"] == -1


def test_tracking_only_in_the_last_second():
    x = _inputs()  # 1 m from the target, t* = 0.5
    assert rewards.track_position(x) == pytest.approx([0.5])
    assert rewards.track_position(_inputs(time_left=np.array([1.5]))) == pytest.approx([0.0])
    steep = _inputs(state=_state(base_pos=np.array([[1.0, 2.7, 0.5]])), cfg=RewardConfig(track_position_slope=1.5))
    assert rewards.track_position(steep) == pytest.approx([1 - 1.5 * 0.3])  # 0.3 m from the target
    h = _inputs(heading=np.array([0.4]), target_heading=np.array([-0.4]))
    assert rewards.track_heading(h) == pytest.approx([1 - 0.5 * 0.8])
    wrapped = _inputs(heading=np.array([3.1]), target_heading=np.array([-3.1]))  # 0.083 rad apart, not 6.2
    assert rewards.track_heading(wrapped) == pytest.approx([1 - 0.5 * (2 * np.pi - 6.2)])


def test_regularisers():
    qd = np.zeros((1, 12)); qd[0, 0] = 10.0; qd[0, 1] = -3.0
    tau = np.zeros((1, 12)); tau[0, 2] = 90.0; tau[0, 3] = -20.0
    s = _state(joint_vel=qd, torque=tau, torque_desired=tau, foot_force=np.array([[800.0, 100, 0, 0]]))
    x = _inputs(state=s)
    assert rewards.joint_velocity(x) == pytest.approx([109.0])
    assert rewards.torque(x) == pytest.approx([8100 + 400])
    assert rewards.joint_velocity_limit(x) == pytest.approx([1.5])
    assert rewards.torque_limit(x) == pytest.approx([10.0])
    assert rewards.feet_force(x) == pytest.approx([100.0 ** 2])


def test_accelerations_and_action_rate():
    prev = _state(foot_vel=np.zeros((1, 4, 3)))
    fv = np.zeros((1, 4, 3)); fv[0, 0] = [0.02, 0, 0]; fv[0, 1] = [0, 0.04, 0]
    s = _state(lin_vel_b=np.array([[0.02, 0, 0]]), ang_vel_b=np.array([[0, 0.2, 0]]), foot_vel=fv)
    t = np.zeros((1, 12)); t[0, 5] = 0.3
    x = _inputs(state=s, prev=prev, targets=t)
    assert rewards.base_acceleration(x) == pytest.approx([1.0 ** 2 + 0.02 * 10.0 ** 2])
    assert rewards.feet_acceleration(x) == pytest.approx([1.0 + 2.0])
    assert rewards.action_rate(x) == pytest.approx([0.09])


def test_indicator_terms():
    slow = _inputs(state=_state(lin_vel_b=np.array([[0.1, 0, 0]])))
    fast = _inputs(state=_state(lin_vel_b=np.array([[0.5, 0, 0]])))
    assert rewards.dont_wait(slow) == [1.0] and rewards.dont_wait(fast) == [0.0]
    arrived = dict(state=slow.state, at_target=np.array([True]))
    assert rewards.dont_wait(_inputs(**arrived)) == [1.0]  # Table 2: at the target too
    assert rewards.dont_wait(_inputs(cfg=RewardConfig(dont_wait_at_target=False), **arrived)) == [0.0]
    q = np.zeros((1, 12)); q[0, 0] = 0.3; q[0, 1] = 0.4
    assert rewards.stand_at_target(_inputs(state=_state(joint_pos=q), at_target=np.array([True]))) == pytest.approx([0.5])
    assert rewards.stand_at_target(_inputs(state=_state(joint_pos=q))) == pytest.approx([0.0])
    assert rewards.collision(_inputs(state=_state(collision=np.array([True])))) == [1.0]
    assert rewards.termination(_inputs(terminated=np.array([True]))) == [1.0]


def test_total_is_weighted_and_scaled_by_dt():
    x = _inputs(terminated=np.array([True]))
    total, terms = rewards.compute(x)
    assert terms["termination"] == pytest.approx([-2e3 * 0.02])
    assert terms["track_position"] == pytest.approx([10 * 0.02 * 0.5])
    assert total == pytest.approx(sum(terms.values()))
    with pytest.raises(ValueError, match="unknown reward terms"):
        RewardConfig(weights={"tracking": 1.0})


def test_overriding_one_weight_keeps_the_paper_values_of_the_others():
    cfg = RewardConfig(weights={"move_to_target": 3.0, "dont_wait": 0.0})
    assert cfg.weights["move_to_target"] == 3.0 and cfg.weights["dont_wait"] == 0.0
    assert cfg.weights["termination"] == PAPER_REWARDS["termination"]


def test_exploration_term_scaled_by_the_fade():
    cfg = RewardConfig(weights={"move_to_target": 2.0})
    moving = _state()
    moving.lin_vel_w[:] = torch.tensor([0.0, 1.0, 0.0])  # from (1, 2) straight at the target (1, 3)
    full = rewards.compute(_inputs(cfg=cfg, state=moving))[1]["move_to_target"]
    half = rewards.compute(_inputs(cfg=cfg, state=moving, shaping_progress=0.5))[1]["move_to_target"]
    assert full[0] > 0 and half == pytest.approx(full / 2)


def test_only_positive_clips_the_total_but_not_the_termination():
    cfg = RewardConfig(only_positive=True)
    x = _inputs(cfg=cfg, state=_state(joint_vel=np.full((1, 12), 10.0)))  # only penalties: total clipped to 0
    assert rewards.compute(x)[0] == pytest.approx([0.0])
    assert rewards.compute(_inputs(state=_state(joint_vel=np.full((1, 12), 10.0))))[0][0] < 0  # paper: no clip
    total, terms = rewards.compute(_inputs(cfg=cfg, terminated=np.array([True])))
    others = sum(v for k, v in terms.items() if k != "termination")
    assert others[0] > 0 and total == pytest.approx(terms["termination"] + others)


def test_unclipped_task_penalties_count_even_when_the_clipped_total_is_zero():
    standing = _state(joint_vel=np.full((1, 12), 10.0))  # penalties only, and slower than dont_wait_speed
    clipped = rewards.compute(_inputs(cfg=RewardConfig(only_positive=True), state=standing))
    assert clipped[0] == pytest.approx([0.0]) and clipped[1]["dont_wait"][0] < 0  # the clip swallowed it
    cfg = RewardConfig(only_positive=True, unclipped=("termination", "dont_wait"))
    total, terms = rewards.compute(_inputs(cfg=cfg, state=standing))
    assert total == pytest.approx(terms["dont_wait"])
    with pytest.raises(ValueError, match="unclipped: unknown reward terms"):
        RewardConfig(unclipped=("dont_wiat",))


def test_velocity_to_target_peaks_at_the_course_speed_towards_the_target():
    def at(v):
        s = _state()
        s.lin_vel_w[:] = torch.tensor(v)
        return rewards.velocity_to_target(_inputs(state=s))[0]  # target straight ahead along +y

    assert at([0.0, 0.8, 0.0]) == pytest.approx(1.0)
    assert at([0.0, 0.0, 0.0]) == pytest.approx(np.exp(-0.64 / 0.25))
    assert at([0.0, 0.4, 0.0]) > at([0.0, 0.0, 0.0]) > at([0.0, -0.4, 0.0])


def test_brake_distance_lowers_the_reference_speed_near_the_target():
    def at(v, brake):
        s = _state()
        s.lin_vel_w[:] = torch.tensor(v)
        return rewards.velocity_to_target(_inputs(state=s, cfg=RewardConfig(brake_distance=brake)))[0]

    # 1 m from the target: with a 2 m brake distance the reference is half the course speed
    assert at([0.0, 0.4, 0.0], 2.0) == pytest.approx(1.0)
    assert at([0.0, 0.8, 0.0], 2.0) == pytest.approx(np.exp(-0.16 / 0.25))
    assert at([0.0, 0.8, 0.0], 0.5) == pytest.approx(1.0)  # farther than the brake distance: full speed


def test_penalties_start_scaled_and_reach_their_weight_as_shaping_fades():
    cfg = RewardConfig(penalty_start_scale=0.1)
    x = dict(cfg=cfg, state=_state(joint_vel=np.full((1, 12), 2.0)), terminated=np.array([True]))
    early = rewards.compute(_inputs(**x))[1]
    late = rewards.compute(_inputs(**x, shaping_progress=1.0))[1]
    assert early["joint_velocity"] == pytest.approx(0.1 * late["joint_velocity"])
    assert early["termination"] == late["termination"]  # not a regularizer
    assert early["track_position"] == late["track_position"]
