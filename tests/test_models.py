"""Student model and the PPO side of stages.rl_config, run through rsl_rl's real runner on a small random VecEnv."""

from __future__ import annotations

import copy

import pytest
import torch
from pydantic import ValidationError
from tensordict import TensorDict

from rsl_rl.env import VecEnv
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils import resolve_class
from sim import layout as L
from stages import rl_config as R
from stages.models import StudentModel

SMALL_NET = {"actor_hidden_dims": (32, 32), "critic_hidden_dims": (32, 32)}  # PPOSettings fields
SMALL_STUDENT = R.StudentSettings(cnn_fc_dims=(32, 16), memory_hidden_dim=32, hidden_dims=(32, 32))


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest: as the stages run torch


class FakeVecEnv(VecEnv):
    """A real rsl_rl VecEnv with random observations of the project's groups and shapes.

    Depth frames are held for `hold` steps (a 15 Hz camera under a 50 Hz policy) and redrawn on reset; episodes have
    staggered lengths so trajectories split at different steps; the reward prefers actions near a fixed function of
    proprioception, so critics and actors have something to fit.
    """

    def __init__(self, num_envs: int = 8, num_terrains: int = 2, episode_length: int = 12, hold: int = 3,
                 seed: int = 0, shapes: dict[str, tuple[int, ...]] | None = None):
        self.num_envs, self.num_actions, self.max_episode_length = num_envs, L.NUM_JOINTS, episode_length
        self.device, self.cfg, self.hold = "cpu", {}, hold
        self.shapes = {g: L.group_shape(g) for g in L.GROUPS} | (shapes or {})
        self.gen = torch.Generator().manual_seed(seed)
        self.episode_length_buf = torch.randint(0, episode_length, (num_envs,), generator=self.gen)
        self.terrain_ids = (torch.arange(num_envs) % num_terrains).float().unsqueeze(-1)
        self.w = torch.randn(self.shapes["proprio"][0], self.num_actions, generator=self.gen) * 0.1
        self.steps = 0
        self.obs = self._draw(torch.ones(num_envs, dtype=torch.bool), None)

    def _draw(self, new_frames: torch.Tensor, last: TensorDict | None) -> TensorDict:
        n = self.num_envs
        obs = {g: torch.randn(n, *s, generator=self.gen) for g, s in self.shapes.items()
               if g not in ("depth", "terrain_id")}
        depth = torch.rand(n, *self.shapes["depth"], generator=self.gen)
        if last is not None:
            depth[~new_frames] = last["depth"][~new_frames]
        obs["depth"], obs["terrain_id"] = depth, self.terrain_ids.clone()
        return TensorDict(obs, batch_size=[n])

    def get_observations(self) -> TensorDict:
        return self.obs

    def step(self, actions: torch.Tensor):
        self.steps += 1
        target = torch.tanh(self.obs["proprio"] @ self.w)
        rewards = 1.0 - (actions.clamp(-3, 3) - target).square().mean(-1)
        self.episode_length_buf += 1
        dones = self.episode_length_buf >= self.max_episode_length
        self.episode_length_buf[dones] = 0
        new_frames = dones | (torch.arange(self.num_envs) + self.steps) % self.hold == 0
        self.obs = self._draw(new_frames, self.obs)
        return self.obs, rewards, dones.long(), {"time_outs": dones.clone(), "log": {}}


def _build(cfg_entry: dict, env: FakeVecEnv, obs_set: str, groups: list[str]) -> StudentModel:
    cls, kwargs = resolve_class(cfg_entry)
    return cls(env.get_observations(), {obs_set: groups}, obs_set, env.num_actions, **kwargs)


def _finetune_cfg(critic_learning_rate: float | None = None, anchor_pull: float = 0.0, **ppo) -> dict:
    ppo = dict(num_steps_per_env=8, num_mini_batches=2, num_learning_epochs=2, learning_rate=1e-3, init_std=0.3,
               schedule="fixed") | ppo
    settings = R.FinetuneSettings(ppo=R.PPOSettings(symmetry=False, **ppo, **SMALL_NET),
                                  critic_learning_rate=critic_learning_rate, anchor_pull=anchor_pull)
    return R.finetune_cfg(settings, SMALL_STUDENT)


def _state(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.clone() for k, v in module.state_dict().items()}


def test_student_and_actor_have_identical_state_dicts():
    env = FakeVecEnv()
    distill = R.distill_cfg(R.DistillSettings(), SMALL_STUDENT, experts=[], terrain_names=[])
    student = _build(distill["student"], env, "student", list(L.STUDENT_OBS))
    actor = _build(_finetune_cfg()["actor"], env, "actor", list(L.STUDENT_OBS))
    a, b = student.state_dict(), actor.state_dict()
    assert list(a) == list(b) and all(a[k].shape == b[k].shape for k in a)
    assert any(k.startswith("encoder.") for k in a) and any(k.startswith("memory.rnn.") for k in a)
    assert student.distribution.std_param.requires_grad is False  # distillation noise is fixed
    assert actor.distribution.std_param.requires_grad is True


@pytest.mark.parametrize("memory", ["lstm", "gru"])
def test_feature_cache_matches_full_computation(memory):
    env = FakeVecEnv(num_envs=6, hold=3)
    cfg = _finetune_cfg()["actor"] | {"memory": memory}
    cached = _build(cfg, env, "actor", list(L.STUDENT_OBS))
    plain = copy.deepcopy(cached)
    plain.reuse_features = False
    obs = env.get_observations()
    with torch.inference_mode():
        for step in range(12):
            if step == 6:  # an optimizer-like in-place weight change must invalidate cached features
                with torch.no_grad():
                    for p in cached.encoder.parameters():
                        p.mul_(1.1)
                plain.load_state_dict(cached.state_dict())
            a, b = cached(obs), plain(obs)
            torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)
            obs, _, dones, _ = env.step(a)
            cached.reset(dones)
            plain.reset(dones)
    cache = cached.feature_cache
    assert cache.frames_encoded < 0.6 * cache.frames_seen  # ~1/3 of frames change per step, plus resets and step 6


def test_recurrent_batch_replay_matches_rollout():
    """PPO's padded-trajectory update recomputes exactly the rollout's actions (hidden states, unpadding, dedupe)."""
    env = FakeVecEnv(num_envs=6, episode_length=5)
    runner = OnPolicyRunner(env, _finetune_cfg(), log_dir=None)
    alg = runner.alg
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(8):
            actions = alg.act(obs)
            obs, rew, dones, extras = env.step(actions)
            alg.process_env_step(obs, rew, dones, extras)
        alg.compute_returns(obs)
    batch = next(alg.storage.recurrent_mini_batch_generator(num_mini_batches=1, num_epochs=1))
    assert batch.masks.shape[1] > env.num_envs  # episodes ended inside the rollout: trajectories were split
    grads = []
    for reuse in (True, False):
        alg.actor.reuse_features = reuse
        alg.actor.zero_grad()
        mean = alg.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0])
        torch.testing.assert_close(mean, batch.old_distribution_params[0], rtol=1e-5, atol=1e-5)
        mean.square().sum().backward()
        grads.append([p.grad.clone() for p in alg.actor.encoder.parameters()])
    for g_reuse, g_plain in zip(*grads):
        torch.testing.assert_close(g_reuse, g_plain, rtol=1e-4, atol=1e-6)


def test_an_elevation_student_with_the_map_in_its_memory_only_replays_its_rollout():
    """head_obs leaves the map out of the head: it reaches the actions only through the memory, as depth does."""
    env = FakeVecEnv(num_envs=6, episode_length=5)
    student = SMALL_STUDENT.model_copy(update={"perception": "elevation", "memory_obs": ("proprio", "elevation_fine"),
                                               "head_obs": ("proprio", "command")})
    settings = R.FinetuneSettings(ppo=R.PPOSettings(symmetry=False, num_steps_per_env=8, **SMALL_NET))
    cfg = R.finetune_cfg(settings, student)
    assert cfg["obs_groups"]["actor"] == list(L.EXPERT_OBS)
    runner = OnPolicyRunner(env, cfg, log_dir=None)
    alg = runner.alg
    assert alg.actor.mlp[0].in_features == 32 + 45 + 6  # memory, proprio, command
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(8):
            obs, rew, dones, extras = env.step(alg.act(obs))
            alg.process_env_step(obs, rew, dones, extras)
        alg.compute_returns(obs)
    batch = next(alg.storage.recurrent_mini_batch_generator(num_mini_batches=1, num_epochs=1))
    mean = alg.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0])
    torch.testing.assert_close(mean, batch.old_distribution_params[0], rtol=1e-5, atol=1e-5)


def test_ppo_runs_with_student_actor():
    env = FakeVecEnv()
    runner = OnPolicyRunner(env, _finetune_cfg(), log_dir=None)
    before = _state(runner.alg.actor)
    runner.learn(num_learning_iterations=2)
    after = runner.alg.actor.state_dict()
    assert any(not torch.equal(before[k], after[k]) for k in before if k.startswith("encoder."))
    assert runner.alg.learning_rate == pytest.approx(1e-3)  # fixed schedule


def test_critic_warmup_leaves_every_actor_parameter_unchanged():
    env = FakeVecEnv()
    runner = OnPolicyRunner(env, _finetune_cfg(), log_dir=None)
    alg = runner.alg
    actor0, critic0 = _state(alg.actor), _state(alg.critic)
    with R.critic_warmup(alg, learning_rate=3e-3, num_learning_epochs=3):
        assert alg.num_learning_epochs == 3 and alg.optimizer.param_groups[0]["lr"] == 3e-3
        runner.learn(num_learning_iterations=2)
    actor1, critic1 = alg.actor.state_dict(), alg.critic.state_dict()
    assert all(torch.equal(actor0[k], actor1[k]) for k in actor0)  # weights, std and normalizer statistics
    assert any(not torch.equal(critic0[k], critic1[k]) for k in critic0)
    assert alg.num_learning_epochs == 2 and alg.learning_rate == pytest.approx(1e-3)
    assert all(p.requires_grad for p in alg.actor.parameters())
    runner.learn(num_learning_iterations=1)  # after warm-up the actor trains again
    assert any(not torch.equal(actor0[k], v) for k, v in alg.actor.state_dict().items())


def test_critic_learning_rate_keeps_the_critic_off_the_actors_schedule():
    env = FakeVecEnv()
    runner = OnPolicyRunner(env, _finetune_cfg(critic_learning_rate=2e-3, schedule="adaptive", desired_kl=1e-9),
                            log_dir=None)
    alg = runner.alg
    critic_groups = alg.optimizer.critic.param_groups
    assert {id(p) for g in critic_groups for p in g["params"]} == {id(p) for p in alg.critic.parameters()}
    with R.critic_warmup(alg, learning_rate=3e-3):
        assert critic_groups[0]["lr"] == alg.optimizer.param_groups[0]["lr"] == 3e-3
        runner.learn(num_learning_iterations=1)
    assert critic_groups[0]["lr"] == 2e-3
    critic0 = _state(alg.critic)
    runner.learn(num_learning_iterations=2)
    # a KL target no step meets: the actor's rate falls towards rsl_rl's floor; the critic's stays, and it learns
    assert alg.optimizer.param_groups[0]["lr"] < 1e-4 and critic_groups[0]["lr"] == 2e-3
    assert any(not torch.equal(critic0[k], v) for k, v in alg.critic.state_dict().items())
    again = OnPolicyRunner(env, _finetune_cfg(critic_learning_rate=2e-3), log_dir=None).alg.optimizer
    again.load_state_dict(alg.optimizer.state_dict())
    assert again.critic.param_groups[0]["lr"] == 2e-3 and len(again.critic.state) == len(alg.optimizer.critic.state)
    shared = OnPolicyRunner(env, _finetune_cfg(), log_dir=None).alg.optimizer
    with pytest.raises(ValueError, match="critic_learning_rate"):
        again.load_state_dict(shared.state_dict())


@pytest.mark.parametrize("critic_learning_rate", [None, 2e-3])
def test_anchor_pull_draws_the_actor_back_to_its_start(critic_learning_rate):
    moved = {}
    for pull in (0.0, 0.5, 1.0):
        torch.manual_seed(0)
        runner = OnPolicyRunner(FakeVecEnv(), _finetune_cfg(critic_learning_rate, anchor_pull=pull), log_dir=None)
        alg = runner.alg
        start = copy.deepcopy(alg.actor)
        alg.set_anchor(start)
        critic0 = _state(alg.critic)
        runner.learn(num_learning_iterations=2)
        ref = dict(start.named_parameters())
        moved[pull] = max(float((p - ref[n]).detach().abs().max()) for n, p in alg.actor.named_parameters()
                          if not n.startswith("distribution."))
        assert any(not torch.equal(critic0[k], v) for k, v in alg.critic.state_dict().items())  # not pulled
    assert moved[1.0] == 0.0 and 0.0 < moved[0.5] < moved[0.0]


def test_expert_ppo_with_symmetry_augmentation_runs():
    env = FakeVecEnv()
    cfg = R.expert_ppo_cfg(R.PPOSettings(num_steps_per_env=8, num_mini_batches=2, num_learning_epochs=1, **SMALL_NET))
    assert cfg["obs_groups"] == {"actor": list(L.EXPERT_OBS), "critic": list(L.CRITIC_OBS)}
    runner = OnPolicyRunner(env, cfg, log_dir=None)
    assert runner.alg.symmetry is not None and runner.alg.symmetry.use_data_augmentation
    before = _state(runner.alg.actor)
    runner.learn(num_learning_iterations=1)
    assert any(not torch.equal(before[k], v) for k, v in runner.alg.actor.state_dict().items())


def test_bad_settings_are_refused():
    env = FakeVecEnv()
    base = _finetune_cfg()["actor"]
    with pytest.raises(KeyError, match="unknown memory block 'transformer'"):
        _build(base | {"memory": "transformer"}, env, "actor", list(L.STUDENT_OBS))
    with pytest.raises(ValueError, match="pool must be one of"):
        _build(base | {"pool": "avg"}, env, "actor", list(L.STUDENT_OBS))
    with pytest.raises(ValueError, match="exactly one image group"):
        _build(base, env, "actor", ["proprio", "command"])
    with pytest.raises(ValueError, match="perception 'elevation' reads no image group, got \\['depth'\\]"):
        _build(base | {"perception": "elevation"}, env, "actor", list(L.STUDENT_OBS))
    with pytest.raises(ValueError, match=r"head_obs \['scan'\] are not flat groups"):
        _build(base | {"head_obs": ["scan"]}, env, "actor", list(L.STUDENT_OBS))
    with pytest.raises(ValueError, match="perception 'elevation' needs memory_obs"):
        _build(base | {"perception": "elevation", "memory_obs": []}, env, "actor", list(L.EXPERT_OBS))
    with pytest.raises(ValidationError, match="gradient_length"):
        R.DistillSettings(num_steps_per_env=24, gradient_length=10)
    with pytest.raises(ValidationError, match="symmetry"):
        R.FinetuneSettings(ppo=R.PPOSettings(symmetry=True))
    with pytest.raises(ValidationError, match="pool"):
        R.StudentSettings(pool="avg")


def test_max_pool_variant_runs_and_is_not_confused_with_stride():
    from stages.models_io import load_student_weights

    env = FakeVecEnv(num_envs=3)
    model = _build(_finetune_cfg()["actor"] | {"pool": "max"}, env, "actor", list(L.STUDENT_OBS))
    stride = _build(_finetune_cfg()["actor"], env, "actor", list(L.STUDENT_OBS))
    with torch.inference_mode():
        assert model(env.get_observations()).shape == (3, L.NUM_JOINTS)
    # same feature map size (the FC layers match), but the conv stacks differ: weights do not cross over silently
    assert model.encoder.fc[0].weight.shape == stride.encoder.fc[0].weight.shape
    with pytest.raises(ValueError, match="not a student of this architecture"):
        load_student_weights(model, {"student_state_dict": stride.state_dict()}, source="stride.pt")


def test_frame_change_detection_is_bitwise_on_every_path():
    from stages.models_encoder import _differs

    gen = torch.Generator().manual_seed(0)
    a = torch.rand(5, 3, 4, 6, 8, generator=gen)  # (T, B, C, H, W) trajectories
    b = a.clone()
    b[1, 2, 3, 5, 7] = torch.nextafter(b[1, 2, 3, 5, 7], torch.tensor(2.0))  # one pixel, one ulp
    b[3, 1, 0, 0, 0] = float("nan")
    expect = torch.zeros(5, 3, 4, dtype=torch.bool)
    expect[1, 2, 3] = expect[3, 1, 0] = True
    assert torch.equal(_differs(a, b), expect)  # NumPy path (CPU, contiguous)
    odd = torch.rand(2, 3, 5, 7, generator=gen)  # odd width: compared as float32, not int64
    odd2 = odd.clone()
    odd2[1, 2, 4, 6] += 1e-3
    assert torch.equal(_differs(odd, odd2), torch.tensor([[False] * 3, [False, False, True]]))
    sliced = a.transpose(3, 4)  # not contiguous: torch's path
    assert torch.equal(_differs(sliced, b.transpose(3, 4)), expect)
    nan_frames = torch.full((1, 1, 2, 2), float("nan"))
    assert not _differs(nan_frames, nan_frames.clone()).any()  # identical bits, even for NaN
