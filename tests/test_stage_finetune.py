"""The finetune stage end to end on the real env, from a foundation made by the real distill stage."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from orchestrator.context import WorkerContext
from stages.base import InputArtifact, StageOutput
from stages.finetune.config import FinetuneConfig
from stages.finetune.stage import POLICY_FILE, FinetuneStage
from stages.models_io import load_checkpoint, read_policy_infos
from test_stage_distill import SMOKE_ENV, TINY_STUDENT, distill, make_expert

INIT_STD = 0.3


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest: as the stages run torch


@pytest.fixture(scope="module")
def foundation(tmp_path_factory) -> InputArtifact:
    root = tmp_path_factory.mktemp("foundation")
    experts = [make_expert(root, "walk"), make_expert(root, "climb")]
    out = distill(root / "distill", experts)
    return InputArtifact("foundation", 1, "foundation", out.path, out.terrains)


def config(**overrides) -> FinetuneConfig:
    cfg = {"terrains": {"walk": 0.5, "climb": 0.3, "parkour_line": 0.2}, "num_envs": 4, "critic_warmup_iterations": 1,
           "iterations": 2, "init_std": INIT_STD, "env": SMOKE_ENV,
           "ppo": {"num_steps_per_env": 8, "num_mini_batches": 1, "critic_hidden_dims": [16]}, **overrides}
    return FinetuneConfig(**cfg)


def finetune(workdir: Path, start: InputArtifact, **overrides) -> StageOutput:
    return FinetuneStage(config(**overrides)).run(WorkerContext(workdir, {"start": start}, 1))


def _student(artifact: InputArtifact) -> dict[str, torch.Tensor]:
    ckpt = load_checkpoint(Path(artifact.path) / POLICY_FILE)
    return ckpt.get("student_state_dict") or ckpt["actor_state_dict"]


def _assert_same_actor(actor: dict, student: dict) -> None:
    assert set(actor) == set(student)
    for k in student:
        if k == "distribution.std_param":  # dropped: fine-tuning starts from its own small std
            assert torch.equal(actor[k], torch.full_like(actor[k], INIT_STD))
        else:
            assert torch.equal(actor[k], student[k]), k


def test_finetune_produces_a_loadable_artifact_that_can_be_finetuned_again(tmp_path, foundation):
    out = finetune(tmp_path / "a", foundation)
    assert out.kind == "finetuned" and out.metadata["parents"] == ["foundation@v1"]
    assert out.terrains == ("walk", "climb", "parkour_line")
    ckpt = load_checkpoint(out.path / POLICY_FILE)
    info = read_policy_infos(ckpt, out.path / POLICY_FILE, "student")
    assert out.env_spec["layout_hash"] == info["layout_hash"]
    assert [r["phase"] for r in ckpt["infos"]["curves"]] == ["critic_warmup", "ppo", "ppo"]
    assert any(not torch.equal(v, _student(foundation)[k]) for k, v in ckpt["actor_state_dict"].items()
               if not k.startswith("distribution."))  # PPO did move the actor

    again = finetune(tmp_path / "b", InputArtifact("ft", 1, "finetuned", out.path, out.terrains),
                     critic_warmup_iterations=0, iterations=1)
    assert again.metadata["parents"] == ["ft@v1"]


def test_ppo_loads_the_foundation_weights_bit_exactly(tmp_path, foundation):
    setup = FinetuneStage(config()).prepare(WorkerContext(tmp_path, {"start": foundation}, 1))
    _assert_same_actor(setup.runner.alg.actor.state_dict(), _student(foundation))


def test_critic_warmup_leaves_every_actor_parameter_unchanged(tmp_path, foundation):
    out = finetune(tmp_path, foundation, critic_warmup_iterations=2, iterations=0)
    ckpt = load_checkpoint(out.path / POLICY_FILE)
    _assert_same_actor(ckpt["actor_state_dict"], _student(foundation))  # weights and normalizer statistics
    curves = ckpt["infos"]["curves"]
    assert [r["phase"] for r in curves] == ["critic_warmup"] * 2 and curves[-1]["loss_value"] > 0


def test_resume_continues_in_the_right_phase(tmp_path, foundation):
    finetune(tmp_path, foundation, critic_warmup_iterations=2, iterations=0)  # "crashes" after the warm-up
    assert load_checkpoint(tmp_path / "checkpoint.pt")["infos"]["phase"] == "critic_warmup"
    out = finetune(tmp_path, foundation, critic_warmup_iterations=2, iterations=1)
    ckpt = load_checkpoint(out.path / POLICY_FILE)
    assert [r["phase"] for r in ckpt["infos"]["curves"]] == ["critic_warmup", "critic_warmup", "ppo"]
    assert ckpt["iter"] == 3 and load_checkpoint(tmp_path / "checkpoint.pt")["infos"]["phase"] == "ppo"


def test_finetuning_from_an_expert_is_refused(tmp_path, foundation):
    expert = make_expert(tmp_path, "walk")
    with pytest.raises(ValueError, match=r"inputs.start expert_walk@v1 is an artifact of kind 'expert', not a student"):
        finetune(tmp_path / "a", expert)
    unlabelled = InputArtifact("mystery", 2, "", expert.path, ("walk",))  # kind unknown: the file tells
    with pytest.raises(ValueError, match=r"inputs.start mystery@v2 is not a student: .*policy.pt: checkpoint holds "
                                         r"a policy of kind 'expert', expected 'student'"):
        finetune(tmp_path / "b", unlabelled)


def test_critic_learning_rate_gives_the_critic_its_own_optimizer(tmp_path, foundation):
    setup = FinetuneStage(config(critic_learning_rate=2e-3)).prepare(WorkerContext(tmp_path, {"start": foundation}, 1))
    optimizer = setup.runner.alg.optimizer
    assert optimizer.critic.param_groups[0]["lr"] == 2e-3 and optimizer.param_groups[0]["lr"] == 1e-4
    _assert_same_actor(setup.runner.alg.actor.state_dict(), _student(foundation))


def test_anchor_is_the_start_student_also_when_resuming(tmp_path, foundation):
    finetune(tmp_path, foundation, anchor_pull=0.01)  # leaves its checkpoint: PPO moved the actor
    setup = FinetuneStage(config(anchor_pull=0.01)).prepare(WorkerContext(tmp_path, {"start": foundation}, 1))
    alg, student = setup.runner.alg, _student(foundation)
    assert setup.phase == "ppo"
    names = {id(p): n for n, p in alg.actor.named_parameters()}
    assert len(alg._anchor) == len(names) - 1  # every weight but the action std
    for p, p0 in alg._anchor:
        assert torch.equal(p0, student[names[id(p)]])
    assert any(not torch.equal(p, p0) for p, p0 in alg._anchor)  # the resumed actor is not the start


def test_frozen_parts_stay_as_distilled_while_the_rest_learns(tmp_path, foundation):
    finetune(tmp_path, foundation, frozen=["memory", "mlp", "obs_normalizer"])  # crashes after PPO (checkpoint left)
    out = finetune(tmp_path, foundation, frozen=["memory", "mlp", "obs_normalizer"], iterations=3)  # resumes frozen
    actor, student = load_checkpoint(out.path / POLICY_FILE)["actor_state_dict"], _student(foundation)
    for k in student:
        if k.startswith(("memory.", "mlp.", "obs_normalizer.")):
            assert torch.equal(actor[k], student[k]), k
    assert any(not torch.equal(actor[k], student[k]) for k in student if k.startswith("encoder."))


def test_freezing_an_unknown_part_is_refused_by_name():
    with pytest.raises(ValueError, match=r"frozen: \['lstm'\] are not parts of the student; choose from"):
        config(frozen=["lstm"])


def test_an_elevation_student_distils_fine_tunes_and_evaluates_without_depth(tmp_path):
    from stages.policy import read_policy

    elevation = {**TINY_STUDENT, "perception": "elevation", "memory_obs": ["proprio", "elevation_fine"]}
    made = distill(tmp_path / "d", [make_expert(tmp_path, "walk")], student=elevation)
    info = read_policy_infos(load_checkpoint(made.path / POLICY_FILE), made.path, "student")
    assert info["obs_groups"] == ["proprio", "command", "elevation_fine"]
    start = InputArtifact("elevation", 1, "foundation", made.path, made.terrains)
    student = _student(start)
    assert not any(k.startswith("encoder.") for k in student)
    # the memory reads proprio (45) and the map (231), as the depth student's reads proprio and the image features
    assert student["memory.rnn.weight_ih_l0"].shape[1] == 45 + 231

    out = finetune(tmp_path / "f", start, iterations=0)
    _assert_same_actor(_student(InputArtifact("f", 1, "finetuned", out.path, out.terrains)), student)
    assert "depth" not in read_policy(out.path).env_obs_groups()
    with pytest.raises(ValueError, match="frozen: the student has no module 'encoder'"):
        finetune(tmp_path / "g", start, frozen=("encoder",))
