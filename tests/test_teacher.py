"""Multi-expert teacher and the distillation -> fine-tuning hand-over, through rsl_rl's real runners."""

from __future__ import annotations

import pytest
import torch

from rsl_rl.runners import DistillationRunner, OnPolicyRunner
from sim import layout as L
from stages import rl_config as R
from stages.models_io import check_layout, load_checkpoint, load_student_weights, policy_infos, read_policy_infos
from stages.teacher import load_teacher, read_expert
from test_models import SMALL_NET, SMALL_STUDENT, FakeVecEnv

DISTILL = R.DistillSettings(num_steps_per_env=6, gradient_length=3)


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest: as the stages run torch


def _save_expert(tmp_path, name: str, terrains: list[str], constant: float | None = None,
                 env: FakeVecEnv | None = None) -> str:
    """Train nothing: build an expert with rsl_rl's PPO runner and save its checkpoint as the expert stage would."""
    env = env or FakeVecEnv()
    cfg = R.expert_ppo_cfg(R.PPOSettings(num_steps_per_env=4, symmetry=False, **SMALL_NET))
    runner = OnPolicyRunner(env, cfg, log_dir=None)
    if constant is not None:  # a policy whose action is `constant` everywhere
        last = runner.alg.actor.mlp[-1]
        torch.nn.init.zeros_(last.weight)
        torch.nn.init.constant_(last.bias, constant)
    path = tmp_path / f"{name}.pt"
    runner.save(str(path), infos=policy_infos("expert", cfg["actor"], cfg["obs_groups"]["actor"],
                                              env.get_observations(), terrains))
    return str(path)


def _distill_runner(env, experts, terrains):
    cfg = R.distill_cfg(DISTILL, SMALL_STUDENT, [e.spec for e in experts], terrains)
    runner = DistillationRunner(env, cfg, log_dir=None)
    load_teacher(runner.alg, experts)
    return runner


def test_teacher_routes_each_env_to_its_terrains_expert(tmp_path):
    experts = [read_expert(_save_expert(tmp_path, "climb", ["climb", "climb_down"], constant=1.5)),
               read_expert(_save_expert(tmp_path, "walk", ["walk"], constant=-0.5))]
    terrains = ["walk", "climb", "climb_down"]
    env = FakeVecEnv(num_envs=9, num_terrains=3)  # env i on terrain i % 3
    runner = _distill_runner(env, experts, terrains)
    with torch.inference_mode():
        actions = runner.alg.teacher(env.get_observations())
    expected = torch.tensor([-0.5, 1.5, 1.5] * 3).unsqueeze(-1).expand(9, L.NUM_JOINTS)
    assert torch.equal(actions, expected)
    assert runner.alg.teacher_loaded


def test_terrain_without_an_expert_is_refused_by_name(tmp_path):
    experts = [read_expert(_save_expert(tmp_path, "walk", ["walk"]))]
    with pytest.raises(ValueError, match=r"\['jump'\] have no expert"):
        _distill_runner(FakeVecEnv(num_terrains=2), experts, ["walk", "jump"])


def test_terrain_id_outside_the_world_is_refused(tmp_path):
    experts = [read_expert(_save_expert(tmp_path, "walk", ["walk"]))]
    runner = _distill_runner(FakeVecEnv(num_terrains=1), experts, ["walk"])
    obs = FakeVecEnv(num_terrains=3).get_observations()
    with pytest.raises(ValueError, match="terrain_id 1 outside"):
        runner.alg.teacher(obs)


def test_expert_with_another_observation_layout_is_refused_naming_both(tmp_path):
    old = FakeVecEnv(shapes={"elevation_fine": (11 * 6,)})  # a coarser map than today's 21 x 11
    experts = [read_expert(_save_expert(tmp_path, "walk", ["walk"], env=old))]
    with pytest.raises(ValueError, match=r"expert 'walk'.*'shape': \[66\].*env provides.*'shape': \[231\]"):
        _distill_runner(FakeVecEnv(num_terrains=1), experts, ["walk"])


def test_checkpoint_without_metadata_is_refused(tmp_path):
    env = FakeVecEnv()
    runner = OnPolicyRunner(env, R.expert_ppo_cfg(R.PPOSettings(symmetry=False, **SMALL_NET)), log_dir=None)
    runner.save(str(tmp_path / "bare.pt"))
    with pytest.raises(ValueError, match="bare.pt: checkpoint has no infos"):
        read_expert(tmp_path / "bare.pt")


def test_distillation_then_ppo_loads_the_foundation_weights_bit_exactly(tmp_path):
    experts = [read_expert(_save_expert(tmp_path, "walk", ["walk"], constant=0.3)),
               read_expert(_save_expert(tmp_path, "climb", ["climb"], constant=-0.3))]
    env = FakeVecEnv(num_terrains=2)
    runner = _distill_runner(env, experts, ["walk", "climb"])
    student0 = {k: v.clone() for k, v in runner.alg.student.state_dict().items()}
    runner.learn(num_learning_iterations=2)
    assert any(not torch.equal(student0[k], v) for k, v in runner.alg.student.state_dict().items())
    path = tmp_path / "foundation.pt"
    runner.save(str(path), infos=policy_infos("student", runner.cfg["student"], runner.cfg["obs_groups"]["student"],
                                              env.get_observations(), ["walk", "climb"]))

    # resume: a fresh distillation runner restores student, teacher and optimizer from its own checkpoint
    resumed = DistillationRunner(env, R.distill_cfg(DISTILL, SMALL_STUDENT, [e.spec for e in experts],
                                                    ["walk", "climb"]), log_dir=None)
    resumed.load(str(path))
    assert resumed.alg.teacher_loaded and resumed.current_learning_iteration == runner.current_learning_iteration

    settings = R.FinetuneSettings(ppo=R.PPOSettings(num_steps_per_env=6, init_std=0.05, schedule="fixed", **SMALL_NET,
                                                    learning_rate=1e-4, symmetry=False))
    foundation = load_checkpoint(path)
    start = read_policy_infos(foundation, path, "student")
    check_layout(start, env.get_observations(), "foundation")
    finetune = OnPolicyRunner(env, R.finetune_cfg(settings, start_model_cfg=start["model_cfg"]),
                              log_dir=None)
    load_student_weights(finetune.alg.actor, foundation, source=path)
    actor = finetune.alg.actor.state_dict()
    student = foundation["student_state_dict"]
    assert set(actor) == set(student)
    for k in student:
        if k == "distribution.std_param":  # dropped: fine-tuning starts from its own small std
            assert torch.equal(actor[k], torch.full_like(actor[k], 0.05))
        else:
            assert torch.equal(actor[k], student[k]), k
    finetune.learn(num_learning_iterations=1)


def test_fine_tuning_from_an_expert_checkpoint_is_refused(tmp_path):
    path = _save_expert(tmp_path, "walk", ["walk"])
    expert = load_checkpoint(path)
    with pytest.raises(ValueError, match="walk.pt: checkpoint holds a policy of kind 'expert', expected 'student'"):
        read_policy_infos(expert, path, "student")
    with pytest.raises(ValueError, match="not a student"):
        R.finetune_cfg(start_model_cfg=expert["infos"]["policy"]["model_cfg"])
    env = FakeVecEnv()
    finetune = OnPolicyRunner(env, R.finetune_cfg(student=SMALL_STUDENT), log_dir=None)
    with pytest.raises(ValueError, match="walk.pt: not a student of this architecture"):
        load_student_weights(finetune.alg.actor, load_checkpoint(path), source=path)


def test_imitation_error_is_reported_per_terrain(tmp_path):
    experts = [read_expert(_save_expert(tmp_path, "walk", ["walk"], constant=0.3)),
               read_expert(_save_expert(tmp_path, "climb", ["climb"], constant=-0.6))]
    env = FakeVecEnv(num_terrains=2)
    runner = _distill_runner(env, experts, ["walk", "climb"])
    alg = runner.alg
    last = alg.student.mlp[-1]
    torch.nn.init.zeros_(last.weight)
    torch.nn.init.zeros_(last.bias)  # the student's mean action is 0 everywhere: its error is the expert's c^2
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(DISTILL.num_steps_per_env):
            obs, rew, dones, extras = env.step(alg.act(obs))
            alg.process_env_step(obs, rew, dones, extras)
    losses, _ = alg.update()
    assert losses["imitation/walk"] == pytest.approx(0.09, rel=1e-5)
    assert losses["imitation/climb"] == pytest.approx(0.36, rel=1e-5)
    assert losses["behavior"] > 0


def test_distillation_update_with_feature_reuse_equals_plain_update(tmp_path):
    """Reusing unchanged frames' features inside truncated-BPTT windows gives the same gradient steps."""
    import copy

    experts = [read_expert(_save_expert(tmp_path, "walk", ["walk"], constant=0.3))]
    env = FakeVecEnv(num_terrains=1, episode_length=5, hold=3)
    runner = _distill_runner(env, experts, ["walk"])
    alg = runner.alg
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(DISTILL.num_steps_per_env):
            obs, rew, dones, extras = env.step(alg.act(obs))
            alg.process_env_step(obs, rew, dones, extras)
    plain = copy.deepcopy(alg)
    plain.student.reuse_features = False
    before = {k: v.clone() for k, v in alg.student.state_dict().items()}
    cache = alg.student.feature_cache
    seen, encoded = cache.frames_seen, cache.frames_encoded
    losses = [a.update()[0]["behavior"] for a in (alg, plain)]
    assert losses[0] == pytest.approx(losses[1], rel=1e-5)
    assert cache.frames_encoded - encoded < 0.7 * (cache.frames_seen - seen)  # frames were actually reused
    reused, reference = alg.student.state_dict(), plain.student.state_dict()
    for k in reference:
        torch.testing.assert_close(reused[k], reference[k], rtol=1e-4, atol=1e-6)
    assert any(not torch.equal(before[k], v) for k, v in reference.items())


def test_a_policy_trained_on_other_pd_gains_is_refused_naming_both():
    from tensordict import TensorDict

    obs = TensorDict({"proprio": torch.zeros(2, 45)}, batch_size=[2])
    info = policy_infos("expert", {}, ["proprio"], obs, actuation={"pd_stiffness": 80.0, "pd_damping": 2.0})
    check_layout(info["policy"], obs, "expert x", {"pd_stiffness": 80.0, "pd_damping": 2.0})  # same: accepted
    with pytest.raises(ValueError, match=r"expert x: trained with actuation .*80.0.* env has .*150.0"):
        check_layout(info["policy"], obs, "expert x", {"pd_stiffness": 150.0, "pd_damping": 2.0})


def test_deterministic_envs_act_with_the_students_mean(tmp_path):
    experts = [read_expert(_save_expert(tmp_path, "walk", ["walk"], constant=0.3))]
    env = FakeVecEnv(num_envs=8, num_terrains=1)
    runner = _distill_runner(env, experts, ["walk"])
    alg = runner.alg
    alg.deterministic_envs = torch.tensor([True, False] * 4)
    with torch.inference_mode():
        actions = alg.act(env.get_observations())
    mean = alg._raw_student.output_mean
    det = alg.deterministic_envs
    assert torch.equal(actions[det], mean[det]) and torch.equal(alg.transition.actions, actions)
    assert (actions[~det] - mean[~det]).abs().min() > 0  # the others keep their noise (sigma 0.2)
