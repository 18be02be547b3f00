"""The config the skill-combination baselines share (torch-free: the orchestrator validates pipelines with it).

`HighLevelConfig` is what the hierarchical and the VAE kind build on: a high-level policy with the student's perception
(`student:`) drives a frozen low level, optionally pre-trained in the distillation setup (`pretrain: true`, DAgger
towards a label on the experts' terrains), then trained with PPO on the `terrains` mix.
"""

from __future__ import annotations

from typing import Any

from pydantic import Field, field_validator

from sim.config import EnvConfig
from sim.layout import CRITIC_OBS, EXPERT_OBS
from stages.base import Input, StageConfig
from stages.limits import ITERATIONS_BOUND, MAX_ITERATIONS, MAX_NUM_ENVS, NUM_ENVS_BOUND
from stages.rl_config import TERRAIN_GROUP, DistillSettings, StudentSettings, student_env_obs
from stages.settings import EnvOverrides, PPOSettings, env_config

# rsl_rl refuses symmetry augmentation with a recurrent actor; the high level is the recurrent student
_PPO = PPOSettings(symmetry=False, init_std=0.2)


class HighLevelConfig(StageConfig):
    INPUTS = {"experts": Input("many", ("expert",))}
    REPLACED = ("terrains", "pretrain_terrains")

    terrains: dict[str, float] = Field(default_factory=lambda: {"walk": 1.0},
                                       description="PPO's terrain mix (the fine-tuning mix, new terrains included)")
    num_envs: int = Field(256, ge=1, le=MAX_NUM_ENVS, description=NUM_ENVS_BOUND)
    pretrain: bool = Field(False, description="first DAgger towards the label of each env's terrain expert")
    pretrain_terrains: dict[str, float] | None = Field(
        None, description="pre-training world; default: every expert's terrains, equal fractions")
    pretrain_iterations: int = Field(100, ge=1, le=MAX_ITERATIONS, description=ITERATIONS_BOUND)
    deterministic_fraction: float = Field(0.0, ge=0.0, lt=1.0, description="as distill's: envs acting with the mean")
    distill: DistillSettings = Field(default_factory=DistillSettings, description="pre-training (DAgger) settings")
    critic_warmup_iterations: int = Field(0, ge=0, le=MAX_ITERATIONS, description="PPO with the actor frozen "
                                          "first (as fine-tuning); " + ITERATIONS_BOUND)
    warmup_learning_rate: float = Field(1e-3, gt=0)
    iterations: int = Field(100, ge=0, le=MAX_ITERATIONS, description="PPO iterations after the "
                            "warm-up; " + ITERATIONS_BOUND)
    ppo: PPOSettings = Field(default_factory=lambda: _PPO)
    student: StudentSettings = Field(default_factory=StudentSettings, description="the high level's network")
    checkpoint_every: int = Field(10, ge=1)
    env: EnvOverrides = Field(default_factory=EnvOverrides, description="EnvConfig overrides (rows, rewards, ...)")
    success_window: int = Field(10, ge=1, description="final success per terrain: mean over the last N iterations")

    @field_validator("ppo", mode="before")
    @classmethod
    def _over_defaults(cls, v: Any) -> Any:
        return {**_PPO.model_dump(), **v} if isinstance(v, dict) else v

    @field_validator("ppo")
    @classmethod
    def _no_symmetry(cls, v: PPOSettings) -> PPOSettings:
        if v.symmetry:
            raise ValueError("ppo.symmetry: rsl_rl's symmetry augmentation does not support the recurrent high level")
        return v

    def env_config(self, terrains: dict[str, float], expert_obs: tuple[str, ...] = (),
                   num_envs: int | None = None, high_level: bool = True) -> EnvConfig:
        """The high level's groups (unless `high_level` is off: the experts alone act), the experts' (and
        `expert_obs` beyond them), the critic's and terrain_id."""
        own = student_env_obs(self.student.model_dump()) if high_level else ()
        groups = tuple(dict.fromkeys(own + EXPERT_OBS + tuple(expert_obs) + CRITIC_OBS + (TERRAIN_GROUP,)))
        return env_config(self.env, terrains=terrains, num_envs=num_envs or self.num_envs, obs_groups=groups,
                          seed=self.seed)
