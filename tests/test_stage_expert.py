"""Expert stage: starting from another expert (`init_from`), with the loaded action std or a new one."""

from __future__ import annotations

import pytest
import torch
from test_stage_evaluate import tiny_expert

from orchestrator.context import WorkerContext
from stages.base import InputArtifact
from stages.models_io import load_checkpoint

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_init_from_loads_the_expert_and_can_reset_its_std(tmp_path):
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage

    start = tiny_expert(tmp_path)
    start_actor = load_checkpoint(start / "policy.pt")["actor_state_dict"]
    cfg = dict(terrains={"walk": 1.0}, num_envs=4, iterations=1, eval_episodes=0, env={"num_rows": 1},
               ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16],
                    "num_mini_batches": 1, "num_learning_epochs": 1, "learning_rate": 1e-12, "schedule": "fixed"})
    inputs = {"init_from": InputArtifact("expert_walk", 1, "expert", start, ("walk",))}
    for std, name in ((None, "kept"), (0.07, "reset")):
        out = ExpertStage(ExpertConfig(**cfg, init_from_std=std)).run(WorkerContext(tmp_path / name, inputs, 1))
        actor = load_checkpoint(out.path / "policy.pt")["actor_state_dict"]
        # a ~0 learning rate: the weights are the loaded ones after the one iteration
        torch.testing.assert_close(actor["mlp.0.weight"], start_actor["mlp.0.weight"])
        want = start_actor["distribution.std_param"] if std is None else torch.full((12,), std)
        torch.testing.assert_close(actor["distribution.std_param"], want, atol=1e-6, rtol=0)
    with pytest.raises(ValueError):
        ExpertConfig(init_from_std=0.0)

    # a policy-only checkpoint (no critic, no optimizer) is a valid start too
    from registry.pack import strip_to_policy

    bare = tmp_path / "bare"
    bare.mkdir()
    strip_to_policy(start / "policy.pt", bare / "policy.pt")
    inputs = {"init_from": InputArtifact("expert_walk", 1, "expert", bare, ("walk",))}
    out = ExpertStage(ExpertConfig(**cfg)).run(WorkerContext(tmp_path / "from_bare", inputs, 1))
    actor = load_checkpoint(out.path / "policy.pt")["actor_state_dict"]
    torch.testing.assert_close(actor["mlp.0.weight"], start_actor["mlp.0.weight"])
