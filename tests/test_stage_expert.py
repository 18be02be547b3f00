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

    # another network size: one line naming the tensor and the field, before torch's list of every mismatch
    inputs = {"init_from": InputArtifact("expert_walk", 1, "expert", start, ("walk",))}  # with its critic
    for field in ("actor_hidden_dims", "critic_hidden_dims"):
        other = dict(cfg, ppo={**cfg["ppo"], field: [8]})
        with pytest.raises(ValueError, match=rf"init_from expert_walk@v1 \(.*policy.pt\): its {field[:-12]} has "
                                             rf"mlp.0.weight of shape \(16, \d+\), this stage builds \(8, \d+\): "
                                             rf"set ppo.{field} to the start's"):
            ExpertStage(ExpertConfig(**other)).run(WorkerContext(tmp_path / field, inputs, 1))


def test_an_expert_that_also_reads_the_scan_starts_from_one_that_does_not(tmp_path):
    from sim.env import ParkourEnv
    from stages.policy import read_policy
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage

    start = tiny_expert(tmp_path)
    cfg = dict(terrains={"walk": 1.0}, num_envs=4, iterations=1, eval_episodes=0, env={"num_rows": 1},
               actor_obs=("proprio", "command", "elevation_fine", "scan"),
               ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16],
                    "num_mini_batches": 1, "num_learning_epochs": 1, "learning_rate": 1e-12, "schedule": "fixed"})
    inputs = {"init_from": InputArtifact("expert_walk", 1, "expert", start, ("walk",))}
    out = ExpertStage(ExpertConfig(**cfg)).run(WorkerContext(tmp_path / "scan", inputs, 1))
    old, new = read_policy(start), read_policy(out.path)
    assert new.obs_groups == ["proprio", "command", "elevation_fine", "scan"]
    w_old, w_new = old.state_dict["mlp.0.weight"], new.state_dict["mlp.0.weight"]
    assert w_new.shape[1] == w_old.shape[1] + 12  # 12 scan rays, their weights still zero (learning rate ~0)
    torch.testing.assert_close(w_new[:, :w_old.shape[1]], w_old)
    assert w_new[:, w_old.shape[1]:].abs().max() < 1e-9

    # the widened weights act exactly as the start policy (the stage's one iteration moved the normalizer)
    from rsl_rl.utils import resolve_class

    from stages.models_io import widen_inputs

    env = ParkourEnv(ExpertConfig(**cfg).env_config(num_envs=8))
    obs = env.get_observations()
    cls, kw = resolve_class(dict(old.info["model_cfg"]))
    wide = cls(obs, {"actor": new.obs_groups}, "actor", 12, **kw)
    wide.load_state_dict(widen_inputs(old.state_dict, old.obs_groups, new.obs_groups, obs, "test"))
    wide.eval()
    with torch.inference_mode():
        torch.testing.assert_close(wide(obs), old.build(obs)(obs))

    with pytest.raises(ValueError, match="can only start one that reads those groups first"):
        bad = {**cfg, "actor_obs": ("proprio", "command", "scan")}
        ExpertStage(ExpertConfig(**bad)).run(WorkerContext(tmp_path / "bad", inputs, 1))
    for groups, msg in ((("proprio", "command", "depth"), "not groups an expert env provides"),
                        (("proprio", "elevation_fine"), "needs proprio and command")):
        with pytest.raises(ValueError, match=msg):
            ExpertConfig(actor_obs=groups)
