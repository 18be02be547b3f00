"""Left-right mirror: involution, physical meaning of each group, and the rsl_rl symmetry extension's call path."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from rsl_rl.extensions import Symmetry
from rsl_rl.storage import RolloutStorage
from sim import layout as L
from stages.symmetry import augment, mirror_actions, mirror_obs

GEN = torch.Generator().manual_seed(0)


def _obs(n: int = 5) -> TensorDict:
    return TensorDict({g: torch.randn(n, *L.group_shape(g), generator=GEN) for g in L.GROUPS}, batch_size=[n])


def _joint(name: str) -> int:
    return L.JOINT_NAMES.index(name)


@pytest.mark.parametrize("group", list(L.GROUPS))
def test_mirroring_twice_is_the_identity(group):
    x = torch.randn(3, 7, *L.group_shape(group), generator=GEN)  # any leading batch dims (PPO's padded [T, B])
    assert torch.equal(mirror_obs(group, mirror_obs(group, x)), x)


def test_mirroring_actions_twice_is_the_identity():
    a = torch.randn(4, L.NUM_JOINTS, generator=GEN)
    assert torch.equal(mirror_actions(mirror_actions(a)), a)


def test_joints_swap_sides_with_haa_negated():
    a = torch.zeros(1, L.NUM_JOINTS)
    a[0, _joint("LF_HAA")], a[0, _joint("LF_HFE")], a[0, _joint("LF_KFE")] = 0.3, 0.5, -0.9
    a[0, _joint("RH_HAA")] = -0.2
    m = mirror_actions(a)[0]
    assert m[_joint("RF_HAA")] == -0.3 and m[_joint("RF_HFE")] == 0.5 and m[_joint("RF_KFE")] == -0.9
    assert m[_joint("LH_HAA")] == 0.2
    assert m[[_joint("LF_HAA"), _joint("LF_HFE"), _joint("LF_KFE"), _joint("RH_HAA")]].abs().sum() == 0


def test_proprio_joint_segments_mirror_like_actions():
    x = torch.randn(6, L.PROPRIO.size, generator=GEN)
    m = mirror_obs("proprio", x)
    for seg in ("joint_pos", "joint_vel", "last_action"):
        sl = L.PROPRIO.slice(seg)
        assert torch.equal(m[:, sl], mirror_actions(x[:, sl]))


def test_base_motion_mirrors_like_vectors_and_pseudo_vectors():
    x = torch.zeros(1, L.PROPRIO.size)
    x[0, L.PROPRIO.slice("base_lin_vel")] = torch.tensor([1.0, 0.4, 0.1])  # forward and to the left
    x[0, L.PROPRIO.slice("base_ang_vel")] = torch.tensor([0.2, 0.3, 0.5])  # rolling, pitching, turning left
    x[0, L.PROPRIO.slice("projected_gravity")] = torch.tensor([0.0, 0.1, -0.99])  # rolled
    m = mirror_obs("proprio", x)[0]
    assert m[L.PROPRIO.slice("base_lin_vel")].tolist() == pytest.approx([1.0, -0.4, 0.1])
    assert m[L.PROPRIO.slice("base_ang_vel")].tolist() == pytest.approx([-0.2, 0.3, -0.5])
    assert m[L.PROPRIO.slice("projected_gravity")].tolist() == pytest.approx([0.0, -0.1, -0.99])


def test_command_target_on_the_left_moves_to_the_right():
    x = torch.zeros(1, L.COMMAND.size)
    x[0, L.COMMAND.slice("target_pos")] = torch.tensor([2.0, 1.0, 0.3])
    x[0, L.COMMAND.slice("heading_error")] = torch.tensor([0.6, 0.8])  # turn left by ~37 degrees
    x[0, L.COMMAND.slice("time_left")] = 4.0
    m = mirror_obs("command", x)[0]
    assert m[L.COMMAND.slice("target_pos")].tolist() == pytest.approx([2.0, -1.0, 0.3])
    assert m[L.COMMAND.slice("heading_error")].tolist() == pytest.approx([-0.6, 0.8])
    assert m[L.COMMAND.slice("time_left")].item() == 4.0


@pytest.mark.parametrize("group,spec", [("elevation_fine", L.ELEVATION_FINE), ("elevation_coarse", L.ELEVATION_COARSE)])
def test_elevation_obstacle_on_the_left_moves_to_the_right(group, spec):
    nx, ny = spec.shape
    grid = torch.zeros(nx, ny)
    grid[nx - 1, ny - 1] = 1.0  # front-left corner (x = +lx/2, y = +ly/2)
    grid[0, ny // 2] = 2.0  # straight behind, on the centre line
    m = mirror_obs(group, grid.reshape(1, -1)).reshape(nx, ny)
    assert m[nx - 1, 0] == 1.0 and m[0, ny // 2] == 2.0 and m.sum() == 3.0


def test_scan_rays_mirror_across_the_forward_axis():
    x = torch.arange(L.SCAN_RAYS, dtype=torch.float32).unsqueeze(0)  # value = ray index, ray k at k*30 deg
    m = mirror_obs("scan", x)[0]
    assert m[0] == 0 and m[6] == 6  # forward and backward rays stay
    assert m[3] == 9 and m[9] == 3 and m[1] == 11  # left (90 deg) <-> right (270 deg)


def test_depth_images_flip_horizontally_and_cameras_keep_their_order():
    x = torch.randn(2, *L.DEPTH_SHAPE, generator=GEN)
    m = mirror_obs("depth", x)
    assert torch.equal(m[:, :, :, 0], x[:, :, :, -1]) and torch.equal(m[:, 2], x[:, 2].flip(-1))
    assert torch.equal(mirror_obs("terrain_id", torch.ones(2, 1)), torch.ones(2, 1))


def test_unknown_group_is_refused_by_name():
    with pytest.raises(KeyError, match="'depth_changed'"):
        mirror_obs("depth_changed", torch.zeros(2, 4))


def _linear_mirror_matrix(fn, dim: int) -> torch.Tensor:
    return fn(torch.eye(dim))  # row i = mirror(e_i), so mirror(x) = x @ M


def test_rsl_rl_symmetry_extension_sees_an_equivariant_policy_as_symmetric():
    """A linear policy symmetrized with our mirrors has zero mirror loss under rsl_rl's own Symmetry code, while a
    generic one does not: the observation and action mirrors are consistent through rsl_rl's call path."""
    groups = list(L.EXPERT_OBS)
    dims = [L.GROUPS[g].size for g in groups]
    m_obs = torch.block_diag(*[_linear_mirror_matrix(lambda x, g=g: mirror_obs(g, x), d) for g, d in zip(groups, dims)])
    m_act = _linear_mirror_matrix(mirror_actions, L.NUM_JOINTS)
    w = torch.randn(sum(dims), L.NUM_JOINTS, generator=GEN)
    w_sym = 0.5 * (w + m_obs @ w @ m_act)  # pi(mirror(o)) = mirror(pi(o))

    class Linear(torch.nn.Module):
        def __init__(self, weight):
            super().__init__()
            self.weight = weight

        def forward(self, obs, **_):
            return torch.cat([obs[g] for g in groups], -1) @ self.weight

    n = 16
    batch = RolloutStorage.Batch(observations=_obs(n), actions=torch.randn(n, L.NUM_JOINTS, generator=GEN),
                                 old_actions_log_prob=torch.zeros(n, 1), values=torch.zeros(n, 1),
                                 advantages=torch.zeros(n, 1), returns=torch.zeros(n, 1))
    sym = Symmetry(env=None, data_augmentation_func="stages.symmetry:augment", use_data_augmentation=True)
    original = batch.observations.clone()
    sym.augment_batch(batch, n)
    assert batch.observations.batch_size[0] == 2 * n and batch.advantages.shape[0] == 2 * n
    assert torch.equal(batch.observations[:n]["proprio"], original["proprio"])
    assert torch.equal(batch.actions[n:], mirror_actions(batch.actions[:n]))
    assert sym.compute_loss(Linear(w_sym), batch, n) < 1e-9
    assert sym.compute_loss(Linear(w), batch, n) > 1e-2


def test_augment_passes_none_through():
    obs, act = augment(env=None, obs=None, actions=torch.zeros(3, L.NUM_JOINTS))
    assert obs is None and act.shape == (6, L.NUM_JOINTS)


def test_mirror_first_used_in_inference_mode_still_supports_autograd():
    with torch.inference_mode():  # float64: a dtype no other test has used, so the index tensors are built here
        mirror_actions(torch.zeros(2, L.NUM_JOINTS, dtype=torch.float64))
    a = torch.randn(2, L.NUM_JOINTS, dtype=torch.float64, requires_grad=True)
    mirror_actions(a).sum().backward()
    assert torch.equal(a.grad[0], mirror_actions(torch.ones(1, L.NUM_JOINTS, dtype=torch.float64))[0])
