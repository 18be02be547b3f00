"""stages.ppo.ExpertPPO: rsl_rl's PPO update (to float rounding) without the extra actor pass of the symmetry loss."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch
from tensordict import TensorDict

from rsl_rl.algorithms import PPO
from sim import layout as L
from stages.ppo import ExpertPPO
from stages.rl_config import expert_ppo_cfg
from stages.settings import PPOSettings

N, T = 16, 4
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _obs(gen: torch.Generator) -> TensorDict:
    return TensorDict({g: torch.randn(N, *L.group_shape(g), generator=gen) for g in L.GROUPS}, batch_size=[N])


def _collected(alg_class, ppo: PPOSettings):
    """The algorithm built from the expert config with `alg_class`, its storage filled with T random steps."""
    cfg = expert_ppo_cfg(ppo)
    cfg["multi_gpu"] = None
    cfg["algorithm"]["class_name"] = f"{alg_class.__module__}:{alg_class.__name__}"
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(1)
    obs = _obs(gen)
    alg = alg_class.construct_algorithm(obs, SimpleNamespace(num_envs=N, num_actions=L.NUM_JOINTS), cfg, "cpu")
    assert type(alg) is alg_class
    with torch.inference_mode():
        for _ in range(T):
            alg.act(obs)
            obs = _obs(gen)
            alg.process_env_step(obs, torch.randn(N, generator=gen), torch.zeros(N), {})
        alg.compute_returns(obs)
    return alg


@pytest.mark.parametrize("mirror_loss", [0.0, 0.5])
def test_expert_ppo_updates_exactly_like_rsl_rl(mirror_loss):
    ppo = PPOSettings(num_steps_per_env=T, num_learning_epochs=2, num_mini_batches=2, actor_hidden_dims=(32, 16),
                      critic_hidden_dims=(32, 16), init_std=0.3, mirror_loss_coeff=mirror_loss, mixed_precision=False,
                      symmetry_fraction=1.0)
    ours, theirs = _collected(ExpertPPO, ppo), _collected(PPO, ppo)
    assert type(ours.symmetry) is not type(theirs.symmetry)
    torch.manual_seed(2)  # the mini-batch order
    ours_losses, _ = ours.update()
    torch.manual_seed(2)
    their_losses, _ = theirs.update()
    assert ours_losses.keys() == their_losses.keys() and "symmetry" in ours_losses
    for k in ours_losses:
        assert ours_losses[k] == pytest.approx(their_losses[k], rel=1e-5, abs=1e-7), k
    for (name, a), b in zip(ours.actor.state_dict().items(), theirs.actor.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6, msg=name)


def _log_ratio(alg) -> torch.Tensor:
    """log pi_new - log pi_old over the stored batch before any optimizer step, with the update's arithmetic."""
    obs, actions = alg.storage.observations.flatten(0, 1), alg.storage.actions.flatten(0, 1)
    with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=alg.use_mixed_precision):
        alg.actor(obs, stochastic_output=True)
        fresh = alg.actor.get_output_log_prob(actions)
    return fresh - alg.storage.actions_log_prob.flatten()


def test_mixed_precision_updates_in_bf16_with_ratios_near_one():
    ppo = PPOSettings(num_steps_per_env=T, num_learning_epochs=1, num_mini_batches=1, actor_hidden_dims=(64, 32),
                      critic_hidden_dims=(64, 32), init_std=0.15, mixed_precision=True)
    alg = _collected(ExpertPPO, ppo)
    assert alg.use_mixed_precision
    # the means rounded to bf16 move the ratios off 1: ~1 % typically, well inside PPO's clip range
    err = _log_ratio(alg).abs()
    assert 0 < float(err.mean()) < 0.02 and float(err.max()) < 0.5 * ppo.clip_param
    before = [p.clone() for p in alg.actor.parameters()]
    losses, _ = alg.update()
    assert all(torch.isfinite(torch.tensor(v)) for v in losses.values())
    assert all(p.dtype == torch.float32 for p in alg.actor.parameters())  # fp32 master weights
    assert any(not torch.equal(a, b) for a, b in zip(before, alg.actor.parameters()))


def test_symmetry_fraction_mirrors_a_moving_half_of_each_mini_batch():
    from rsl_rl.storage import RolloutStorage

    from stages.ppo import ReusedMeansSymmetry
    from stages.symmetry import augment, mirror_actions, mirror_obs

    sym = ReusedMeansSymmetry(None, augment, True, False, 0.0, fraction=0.5, num_mini_batches=2)
    gen = torch.Generator().manual_seed(3)
    b, seen = 8, {0: [], 1: []}
    for call in range(4):  # 2 epochs x 2 mini-batches
        obs, actions = _obs(gen)[:b], torch.randn(b, L.NUM_JOINTS, generator=gen)
        mean, std = torch.randn(b, L.NUM_JOINTS, generator=gen), torch.rand(b, L.NUM_JOINTS, generator=gen) + 0.1
        ids = torch.arange(b, dtype=torch.float32)[:, None]
        batch = RolloutStorage.Batch(observations=obs, actions=actions, values=ids, advantages=ids, returns=ids,
                                     old_actions_log_prob=ids, old_distribution_params=(mean, std))
        sym.augment_batch(batch, b)
        k = b // 2
        assert batch.observations.batch_size[0] == 2 * k == b  # the update's cost without symmetry
        picked = batch.values[:k, 0].long()
        seen[call % 2].append(picked)
        torch.testing.assert_close(batch.values[k:], batch.values[:k])
        torch.testing.assert_close(batch.observations["proprio"][k:], mirror_obs("proprio", obs["proprio"][picked]))
        torch.testing.assert_close(batch.actions[k:], mirror_actions(actions[picked]))
        old_mean, old_std = batch.old_distribution_params
        torch.testing.assert_close(old_mean[k:], mirror_actions(mean[picked]))
        assert old_std.shape == (b, L.NUM_JOINTS) and bool((old_std > 0).all())
    for minibatch in seen.values():  # over the two epochs each sample is picked exactly once
        assert sorted(torch.cat(minibatch).tolist()) == list(range(b))


def test_symmetry_fraction_half_runs_the_update_on_mini_batches_of_their_own_size():
    base = dict(num_steps_per_env=T, num_learning_epochs=2, num_mini_batches=2, actor_hidden_dims=(32, 16),
                critic_hidden_dims=(32, 16), init_std=0.3, mixed_precision=False)
    sizes = {}
    for fraction in (1.0, 0.5):
        alg = _collected(ExpertPPO, PPOSettings(**base, symmetry_fraction=fraction))
        rows: list[int] = []
        alg.critic.register_forward_hook(lambda m, args, out: rows.append(out.shape[0]))
        before = [p.clone() for p in alg.actor.parameters()]
        losses, _ = alg.update()
        assert all(torch.isfinite(torch.tensor(v)) for v in losses.values())
        assert any(not torch.equal(a, b) for a, b in zip(before, alg.actor.parameters()))
        sizes[fraction] = set(rows)
    assert sizes == {1.0: {N * T}, 0.5: {N * T // 2}}  # mini-batch N*T/2, doubled or not


def test_symmetry_fraction_half_adapts_the_learning_rate_on_the_originals_kl():
    ppo = PPOSettings(num_steps_per_env=T, num_learning_epochs=2, num_mini_batches=2, actor_hidden_dims=(32, 16),
                      critic_hidden_dims=(32, 16), init_std=0.3, mixed_precision=False, symmetry_fraction=0.5)
    alg = _collected(ExpertPPO, ppo)
    rows: list[int] = []
    kl = alg.actor.distribution.kl_divergence
    alg.actor.distribution.kl_divergence = lambda old, new: rows.append(old[0].shape[0]) or kl(old, new)
    alg.update()
    # mini-batches of N*T/2: a quarter of the samples and their mirror images; the KL reads the quarter alone
    assert rows == [N * T // 4] * 4


def test_symmetry_fraction_between_half_and_one_is_refused():
    with pytest.raises(ValueError, match="symmetry_fraction must be 1 or at most 0.5"):
        PPOSettings(symmetry_fraction=0.7)


def test_mixed_precision_auto_follows_the_cpu_flags(tmp_path):
    from stages.rl_config import cpu_has_bf16

    plain, bf16 = tmp_path / "plain", tmp_path / "bf16"
    plain.write_text("processor\t: 0\nflags\t\t: fpu sse avx2 avx512f\n")
    bf16.write_text("processor\t: 0\nflags\t\t: fpu sse avx512f avx512_bf16\n")
    assert not cpu_has_bf16(str(plain)) and cpu_has_bf16(str(bf16)) and not cpu_has_bf16(str(tmp_path / "none"))
    assert PPOSettings().mixed_precision is False  # fp32 unless asked for: bf16 learned less per iteration
    resolved = expert_ppo_cfg(PPOSettings(mixed_precision="auto"))["algorithm"]["use_mixed_precision"]
    assert resolved is cpu_has_bf16()  # the runner config (what an artifact records) holds the choice, not "auto"
    assert expert_ppo_cfg(PPOSettings(mixed_precision=False))["algorithm"]["use_mixed_precision"] is False
