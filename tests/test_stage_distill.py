"""The distill stage end to end on the real env: experts from the real expert stage, a tiny depth student."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import torch

from orchestrator.context import WorkerContext
from stages.artifacts import trained_on
from stages.base import InputArtifact, StageOutput
from stages.distill.config import DistillConfig
from stages.distill.stage import POLICY_FILE, DistillStage
from stages.expert.config import ExpertConfig
from stages.expert.stage import ExpertStage
from stages.models_io import load_checkpoint, read_policy_infos

TINY_STUDENT = {"cnn_channels": [4, 8, 8], "cnn_fc_dims": [32, 16], "memory_hidden_dim": 32, "hidden_dims": [32, 32]}
SMOKE_ENV = {"num_rows": 2}


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest: as the stages run torch


def make_expert(root: Path, terrain: str, env: dict | None = None) -> InputArtifact:
    """One iteration of the real expert stage with tiny nets: a genuine (untrained) expert artifact."""
    cfg = ExpertConfig(terrains={terrain: 1.0}, num_envs=4, iterations=1, eval_episodes=0, env=env or SMOKE_ENV,
                       ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16]})
    out = ExpertStage(cfg).run(WorkerContext(root / f"expert_{terrain}", {}, 1))
    return InputArtifact(f"expert_{terrain}", 1, "expert", out.path, out.terrains)


def constant_expert(src: InputArtifact, root: Path, value: float) -> InputArtifact:
    """A copy of `src` whose actor outputs `value` on every joint: a trivially imitable teacher."""
    ckpt = load_checkpoint(Path(src.path) / POLICY_FILE)
    actor = ckpt["actor_state_dict"]
    last = max((k for k in actor if k.startswith("mlp.") and k.endswith(".weight")), key=lambda k: int(k.split(".")[1]))
    actor[last].zero_()
    actor[last.replace("weight", "bias")].fill_(value)
    out = root / f"{src.name}_const"
    out.mkdir(parents=True)
    torch.save(ckpt, out / POLICY_FILE)
    return InputArtifact(f"{src.name}_const", 1, "expert", out, src.terrains)


def distill(workdir: Path, experts: list[InputArtifact], **overrides) -> StageOutput:
    cfg = {"num_envs": 4, "iterations": 2, "env": SMOKE_ENV, "student": TINY_STUDENT,
           "distill": {"num_steps_per_env": 8, "gradient_length": 4}, **overrides}
    return DistillStage(DistillConfig(**cfg)).run(WorkerContext(workdir, {"experts": experts}, 1))


@pytest.fixture(scope="module")
def experts(tmp_path_factory) -> list[InputArtifact]:
    root = tmp_path_factory.mktemp("experts")
    return [make_expert(root, "walk"), make_expert(root, "climb")]


def test_distill_produces_a_loadable_foundation_and_resumes(tmp_path, experts):
    out = distill(tmp_path, experts)
    assert out.kind == "foundation" and out.terrains == ("walk", "climb")
    assert out.metadata["parents"] == ["expert_walk@v1", "expert_climb@v1"]
    assert {"imitation_loss", "imitation_loss_walk", "imitation_loss_climb"} <= set(out.metrics)
    ckpt = load_checkpoint(out.path / POLICY_FILE)
    info = read_policy_infos(ckpt, out.path / POLICY_FILE, "student")
    assert info["obs_groups"] == ["proprio", "command", "depth"] and out.env_spec["layout_hash"] == info["layout_hash"]
    assert ckpt["iter"] == 2 and (out.path / "curves.csv").exists()
    first = ckpt["infos"]["curves"]

    # a restart in the same workdir continues from the checkpoint instead of starting over
    resumed = load_checkpoint(distill(tmp_path, experts, iterations=3).path / POLICY_FILE)
    assert resumed["iter"] == 3
    assert resumed["infos"]["curves"][:2] == first and len(resumed["infos"]["curves"]) == 3  # timings included
    assert len((tmp_path / "metrics.jsonl").read_text().splitlines()) == 3  # only iteration 3 ran again


def test_distillation_loss_falls_by_half(tmp_path, experts):
    teachers = [constant_expert(experts[0], tmp_path, 0.5), constant_expert(experts[1], tmp_path, -0.5)]
    t0 = time.perf_counter()
    out = distill(tmp_path / "run", teachers, iterations=20,
                  distill={"num_steps_per_env": 8, "gradient_length": 2, "learning_rate": 3e-3})
    curves = load_checkpoint(out.path / POLICY_FILE)["infos"]["curves"]
    losses = [row["loss_behavior"] for row in curves]
    print(f"behavior loss {losses[0]:.4f} -> {losses[-1]:.4f} in {time.perf_counter() - t0:.1f} s")
    assert losses[-1] <= 0.5 * losses[0]
    assert {"loss_imitation/walk", "loss_imitation/climb"} <= set(curves[-1])


def test_each_terrain_takes_its_experts_range_unless_the_pipeline_sets_one(tmp_path, experts):
    from stages.experts import read_experts, teacher_ranges

    climb = make_expert(tmp_path, "climb", {**SMOKE_ENV, "difficulty_ranges": {"climb": [0.1, 0.2]}})
    out = distill(tmp_path / "run", [experts[0], climb], iterations=1)
    assert trained_on(out.path) == {"walk": (0.0, 1.0), "climb": (0.1, 0.2)}  # what the student's world was

    inputs = [experts[0], climb]
    mix = {"walk": 1.0, "climb": 1.0}
    own = DistillConfig(env={"difficulty_ranges": {"climb": [0.0, 0.05]}})
    assert teacher_ranges(own, inputs, read_experts(inputs), mix).env.given()["difficulty_ranges"] == {
        "climb": [0.0, 0.05], "walk": [0.0, 1.0]}
    everywhere = DistillConfig(env={"difficulty_range": [0.0, 0.5]})  # one range for all: the pipeline's
    assert teacher_ranges(everywhere, inputs, read_experts(inputs), mix) is everywhere


def test_terrain_without_an_expert_is_refused_by_name(tmp_path, experts):
    with pytest.raises(ValueError, match=r"config.terrains \['jump'\] have no expert.*cover \['walk', 'climb'\]"):
        distill(tmp_path, experts, terrains={"walk": 1.0, "jump": 1.0})


def test_expert_with_another_observation_layout_is_refused_naming_both(tmp_path, experts):
    # an expert trained when the fine elevation map was 11 x 6: its stored layout (and hash) differ from today's env
    ckpt = load_checkpoint(Path(experts[0].path) / POLICY_FILE)
    policy = ckpt["infos"]["policy"]
    policy["obs_layout"]["elevation_fine"]["shape"] = [66]
    policy["layout_hash"] = "0" * len(policy["layout_hash"])
    (tmp_path / "old").mkdir()
    torch.save(ckpt, tmp_path / "old" / POLICY_FILE)
    old = InputArtifact("expert_old", 3, "expert", tmp_path / "old", ("walk",))
    with pytest.raises(ValueError, match=r"expert expert_old@v3 .*policy.pt.*'shape': \[66\].*env provides.*"
                                         r"'shape': \[231\]"):
        distill(tmp_path / "run", [old])


def test_non_expert_input_is_refused(tmp_path, experts):
    wrong = InputArtifact("distill", 1, "foundation", experts[0].path, ("walk",))
    with pytest.raises(ValueError, match=r"must be expert artifacts; got \['distill@v1 \(foundation\)'\]"):
        distill(tmp_path, [wrong])


def test_an_expert_that_reads_the_scan_labels_its_terrain(tmp_path, experts):
    cfg = ExpertConfig(terrains={"tables": 1.0}, num_envs=4, iterations=1, eval_episodes=0, env=SMOKE_ENV,
                       actor_obs=("proprio", "command", "elevation_fine", "scan"),
                       ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16]})
    made = ExpertStage(cfg).run(WorkerContext(tmp_path / "expert_tables", {}, 1))
    tables = InputArtifact("expert_tables", 1, "expert", made.path, made.terrains)
    out = distill(tmp_path / "d", [experts[0], tables])
    assert out.terrains == ("walk", "tables") and out.metrics["imitation_loss_tables"] >= 0.0


def test_distillation_continues_a_start_student(tmp_path, experts):
    first = distill(tmp_path / "a", experts)
    start = InputArtifact("foundation", 1, "foundation", first.path, first.terrains)
    # a vanishing learning rate: one iteration leaves the start's weights (the noise std is this run's own)
    cfg = DistillConfig(num_envs=4, iterations=1, env=SMOKE_ENV, student=TINY_STUDENT, action_noise_std=0.3,
                        deterministic_fraction=0.5,
                        distill={"num_steps_per_env": 8, "gradient_length": 4, "learning_rate": 1e-12})
    out = DistillStage(cfg).run(WorkerContext(tmp_path / "b", {"experts": experts, "start": start}, 1))
    assert out.metadata["parents"] == ["expert_walk@v1", "expert_climb@v1", "foundation@v1"]
    before = load_checkpoint(first.path / POLICY_FILE)["student_state_dict"]
    after = load_checkpoint(out.path / POLICY_FILE)["student_state_dict"]
    for k, v in before.items():
        if "normalizer" in k:  # the running statistics go on from the start's: its count plus this run's samples
            if k.endswith("count"):
                assert after[k] == v + 4 * 8, k
        elif k.startswith("distribution."):
            assert torch.allclose(after[k], torch.full_like(v, 0.3)), k
        else:
            assert torch.allclose(after[k], v, atol=1e-8), k
    expert_start = InputArtifact("expert_walk", 1, "expert", experts[0].path, ("walk",))
    with pytest.raises(ValueError, match=r"distill: inputs.start expert_walk@v1 is an artifact of kind 'expert'"):
        DistillStage(cfg).run(WorkerContext(tmp_path / "c", {"experts": experts, "start": expert_start}, 1))


def test_deterministic_envs_are_a_seeded_share():
    from stages.experts import deterministic_envs

    cfg = DistillConfig(deterministic_fraction=0.25, seed=3)
    mask = deterministic_envs(cfg, 128)
    assert mask.sum() == 32 and torch.equal(mask, deterministic_envs(cfg, 128))
    assert not torch.equal(mask, deterministic_envs(cfg.model_copy(update={"seed": 4}), 128))
    assert deterministic_envs(DistillConfig(), 128) is None


def test_the_belief_decoder_learns_the_map_and_leaves_the_imitation_loss_as_it_was(tmp_path, experts):
    decoder = {"student": {**TINY_STUDENT, "reconstruct": "elevation_fine"}}
    frozen = {"num_steps_per_env": 8, "gradient_length": 4, "learning_rate": 1e-12}
    # no learning: the imitation loss logged with the decoder's term on equals the one without it
    plain = distill(tmp_path / "plain", experts, iterations=2, **decoder, distill=frozen)
    both = distill(tmp_path / "both", experts, iterations=2, **decoder,
                   distill={**frozen, "reconstruction_coef": 1.0})
    rows = [load_checkpoint(o.path / POLICY_FILE)["infos"]["curves"] for o in (plain, both)]
    assert [r["loss_behavior"] for r in rows[0]] == pytest.approx([r["loss_behavior"] for r in rows[1]], rel=1e-5)
    assert "loss_reconstruction" not in rows[0][-1] and rows[1][-1]["loss_reconstruction"] > 0

    learning = distill(tmp_path / "learn", experts, iterations=15, **decoder,
                       distill={"num_steps_per_env": 8, "gradient_length": 4, "learning_rate": 3e-3,
                                "reconstruction_coef": 1.0})
    recon = [r["loss_reconstruction"] for r in load_checkpoint(learning.path / POLICY_FILE)["infos"]["curves"]]
    assert recon[-1] <= 0.5 * recon[0]


def test_a_reconstruction_loss_without_a_decoder_is_refused(tmp_path, experts):
    from pydantic import ValidationError

    with pytest.raises(ValueError, match=r"reconstruction_coef > 0 needs a student with a decoder"):
        distill(tmp_path, experts, distill={"num_steps_per_env": 8, "gradient_length": 4, "reconstruction_coef": 1.0})
    with pytest.raises(ValidationError, match=r"reconstruct: 'depth' is not a flat observation group"):
        DistillConfig(student={"reconstruct": "depth"})
