"""Distillation stage config (torch-free: the orchestrator validates pipelines with it)."""

from __future__ import annotations

from pydantic import Field

from sim.config import EnvConfig
from sim.layout import EXPERT_OBS
from registry.contract import STUDENT_KINDS
from stages.base import Input, StageConfig
from stages.limits import ITERATIONS_BOUND, MAX_ITERATIONS, MAX_NUM_ENVS, NUM_ENVS_BOUND
from stages.rl_config import TERRAIN_GROUP, DistillSettings, StudentSettings, student_env_obs
from stages.settings import EnvOverrides, env_config


class DistillConfig(StageConfig):
    """Multi-expert DAgger: the depth student acts (with Gaussian action noise), each env's terrain expert labels."""

    # `start`: continue distilling a student (a foundation or fine-tuned artifact) instead of a fresh one;
    # `dataset`: recorded expert roll-outs (the record stage) it first learns from by behaviour cloning
    INPUTS = {"experts": Input("many", ("expert",)), "start": Input("optional", STUDENT_KINDS),
              "dataset": Input("optional", ("dataset",))}
    OUTPUT = "foundation"
    REPLACED = ("terrains",)

    terrains: dict[str, float] | None = Field(
        None, description="terrain mix of the world; default: every expert's terrains, equal fractions")
    num_envs: int = Field(256, ge=1, le=MAX_NUM_ENVS, description=NUM_ENVS_BOUND)
    iterations: int = Field(1000, ge=1, le=MAX_ITERATIONS, description=ITERATIONS_BOUND)
    action_noise_std: float = Field(0.2, gt=0, description="sigma of the noise on the student's actions")
    deterministic_fraction: float = Field(
        0.0, ge=0.0, lt=1.0, description="share of envs (a fixed seeded draw) where the student acts with its mean, "
        "so DAgger also labels the states its noise-free policy reaches")
    checkpoint_every: int = Field(10, ge=1)
    distill: DistillSettings = Field(default_factory=DistillSettings)
    student: StudentSettings = Field(default_factory=StudentSettings)
    env: EnvOverrides = Field(default_factory=EnvOverrides, description="EnvConfig overrides (rows, rewards, ...)")
    success_window: int = Field(10, ge=1, description="final success per terrain: mean over the last N iterations")
    bc_epochs: int = Field(10, ge=0, le=100_000, description="with inputs.dataset: passes of behaviour cloning over "
                           "the recorded sequences before the DAgger iterations (stages/distill/bc.py)")
    bc_batch_sequences: int = Field(64, ge=1, le=65_536, description="recorded sequences per behaviour-cloning "
                                    "update (rsl_rl's distillation update over a (sequence_length, batch) storage)")

    def settings(self) -> DistillSettings:
        """The rsl_rl settings with the top-level noise sigma (the field pipelines set)."""
        return self.distill.model_copy(update={"action_noise_std": self.action_noise_std})

    def env_config(self, terrains: dict[str, float], num_envs: int | None = None,
                   expert_obs: tuple[str, ...] = (), student_obs: tuple[str, ...] | None = None) -> EnvConfig:
        """The student's groups (default: those of `student.perception` and its `reconstruct` target), the experts'
        (elevation; `expert_obs`: the groups they read beyond it, e.g. the scan) and terrain_id, which routes each env
        to its expert."""
        if student_obs is None:
            student_obs = student_env_obs(self.student.model_dump())
        groups = tuple(dict.fromkeys(tuple(student_obs) + EXPERT_OBS + tuple(expert_obs) + (TERRAIN_GROUP,)))
        return env_config(self.env, terrains=terrains, num_envs=num_envs or self.num_envs, obs_groups=groups,
                          seed=self.seed)
