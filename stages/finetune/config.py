"""Fine-tuning stage config (torch-free: the orchestrator validates pipelines with it)."""

from __future__ import annotations

from typing import Any

from pydantic import Field, field_validator, model_validator

from sim.config import EnvConfig
from sim.layout import CRITIC_OBS, STUDENT_OBS
from registry.contract import STUDENT_KINDS
from stages.base import Input, StageConfig
from stages.limits import ITERATIONS_BOUND, MAX_ITERATIONS, MAX_NUM_ENVS, NUM_ENVS_BOUND
from stages.rl_config import TERRAIN_GROUP, FinetuneSettings
from stages.settings import EnvOverrides, PPOSettings, env_config

_DEFAULT = FinetuneSettings()
STUDENT_PARTS = ("encoder", "memory", "mlp", "obs_normalizer")  # stages.models.StudentModel's top-level modules


class FinetuneConfig(StageConfig):
    """RL fine-tuning of a student: critic warm-up with the actor frozen, then PPO at a fixed, low learning rate."""

    INPUTS = {"start": Input("one", STUDENT_KINDS)}
    OUTPUT = "finetuned"
    REPLACED = ("terrains",)

    terrains: dict[str, float] = Field(default_factory=lambda: {"walk": 1.0},
                                       description="terrain mix, e.g. the previous terrains plus a new one at 0.03")
    num_envs: int = Field(256, ge=1, le=MAX_NUM_ENVS, description=NUM_ENVS_BOUND)
    critic_warmup_iterations: int = Field(_DEFAULT.warmup_iterations, ge=0, le=MAX_ITERATIONS,
                                          description=ITERATIONS_BOUND)
    iterations: int = Field(1500, ge=0, le=MAX_ITERATIONS, description="PPO iterations after the warm-up (0: "
                            "warm-up only); " + ITERATIONS_BOUND)
    learning_rate: float = Field(_DEFAULT.ppo.learning_rate, gt=0, description="fixed; 10x below expert training")
    init_std: float = Field(_DEFAULT.ppo.init_std, gt=0, description="replaces the loaded action std")
    warmup_learning_rate: float = Field(_DEFAULT.warmup_learning_rate, gt=0)
    warmup_num_learning_epochs: int = Field(_DEFAULT.warmup_num_learning_epochs, gt=0)
    critic_learning_rate: float | None = Field(
        None, gt=0, description="the critic's own fixed rate after the warm-up (None: the actor's, schedule included)")
    anchor_pull: float = Field(_DEFAULT.anchor_pull, ge=0, le=1,
                               description="per optimizer step, the share of the way the actor moves back to the start")
    # Parts of the student PPO leaves as distilled (top-level modules: encoder, memory, mlp, obs_normalizer). In a
    # collapsed fine-tuning the encoder's share of the update alone raised walk, climb and the parkour line, the
    # memory's or the head's alone broke walking; the encoder learning alone collapsed all the same.
    frozen: tuple[str, ...] = Field((), description="student modules kept fixed (weights, normalizer statistics)")
    checkpoint_every: int = Field(10, ge=1)
    ppo: PPOSettings = Field(default_factory=lambda: _DEFAULT.ppo,
                             description="other PPO settings (learning_rate / init_std are the top-level fields)")
    env: EnvOverrides = Field(default_factory=EnvOverrides, description="EnvConfig overrides (rows, rewards, ...)")
    success_window: int = Field(10, ge=1, description="final success per terrain: mean over the last N iterations")

    @field_validator("ppo", mode="before")
    @classmethod
    def _over_finetune_defaults(cls, v: Any) -> Any:
        # a partial `ppo:` block overrides the fine-tuning defaults (fixed schedule, no symmetry), not PPOSettings'
        return {**_DEFAULT.ppo.model_dump(), **v} if isinstance(v, dict) else v

    @field_validator("frozen")
    @classmethod
    def _known_parts(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if unknown := [m for m in v if m not in STUDENT_PARTS]:
            raise ValueError(f"frozen: {unknown} are not parts of the student; choose from {list(STUDENT_PARTS)}")
        return tuple(dict.fromkeys(v))

    @model_validator(mode="after")
    def _valid(self) -> "FinetuneConfig":
        self.settings()  # refuses symmetry with the recurrent student
        return self

    def settings(self) -> FinetuneSettings:
        ppo = self.ppo.model_copy(update={"learning_rate": self.learning_rate, "init_std": self.init_std})
        return FinetuneSettings.model_validate({
            "ppo": ppo.model_dump(), "warmup_iterations": self.critic_warmup_iterations,
            "warmup_learning_rate": self.warmup_learning_rate,
            "warmup_num_learning_epochs": self.warmup_num_learning_epochs,
            "critic_learning_rate": self.critic_learning_rate, "anchor_pull": self.anchor_pull})

    def env_config(self, num_envs: int | None = None, student_obs: tuple[str, ...] = STUDENT_OBS) -> EnvConfig:
        """`student_obs`: the start student's groups (an elevation student needs no depth rendered)."""
        groups = tuple(dict.fromkeys(tuple(student_obs) + CRITIC_OBS + (TERRAIN_GROUP,)))
        return env_config(self.env, terrains=self.terrains, num_envs=num_envs or self.num_envs,
                          obs_groups=groups, seed=self.seed)
