"""Expert stage config (torch-free: the orchestrator validates pipelines with it)."""

from __future__ import annotations

from pydantic import Field, field_validator

from sim.config import EnvConfig
from sim.layout import CRITIC_OBS, EXPERT_OBS
from stages.base import Input, StageConfig
from stages.limits import EPISODES_BOUND, ITERATIONS_BOUND, MAX_EPISODES, MAX_ITERATIONS, MAX_NUM_ENVS, NUM_ENVS_BOUND
from stages.settings import EnvOverrides, PPOSettings, env_config

EXPERT_ENV_OBS = tuple(dict.fromkeys(EXPERT_OBS + CRITIC_OBS + ("terrain_id",)))


class ExpertConfig(StageConfig):
    """PPO on one terrain (or a mix) with elevation-map perception: the paper's expert skill training."""

    # a typo in an input name is a load error, not training from scratch
    INPUTS = {"init_from": Input("optional", ("expert",))}
    OUTPUT = "expert"
    REPLACED = ("terrains",)

    terrains: dict[str, float] = Field(default_factory=lambda: {"walk": 1.0})
    num_envs: int = Field(256, ge=1, le=MAX_NUM_ENVS, description=NUM_ENVS_BOUND)
    iterations: int = Field(300, ge=1, le=MAX_ITERATIONS, description=ITERATIONS_BOUND)
    checkpoint_every: int = Field(10, ge=1)
    ppo: PPOSettings = Field(default_factory=PPOSettings)
    env: EnvOverrides = Field(default_factory=EnvOverrides, description="EnvConfig overrides (rows, rewards, ...)")
    eval_episodes: int = Field(64, ge=0, le=MAX_EPISODES, description="final success per difficulty row, "
                               "episodes per row; " + EPISODES_BOUND)
    # A policy trained with a large std can come to rely on its noise (the laptop walk expert: 94 % success with
    # sampled actions, 0 % with the mean); starting from a smaller one trains the gait the mean will execute.
    init_from_std: float | None = Field(None, gt=0, description="action std after loading `init_from` (default: "
                                        "the loaded one)")
    # What the actor reads. The paper's experts see the elevation map; one that must tell an overhang from a wall
    # (tables: the map holds the table top) can add the lidar-like scan. Groups appended to an `init_from` expert's
    # start with zero weights, so the loaded policy acts exactly as before until it learns to use them.
    actor_obs: tuple[str, ...] = EXPERT_OBS

    @field_validator("actor_obs")
    @classmethod
    def _actor_obs(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if unknown := [g for g in v if g not in EXPERT_ENV_OBS]:
            raise ValueError(f"actor_obs: {unknown} are not groups an expert env provides; choose from "
                             f"{list(EXPERT_ENV_OBS)}")
        if len(set(v)) != len(v) or not {"proprio", "command"} <= set(v):
            raise ValueError(f"actor_obs: needs proprio and command, each group once; got {list(v)}")
        return v

    def env_config(self, num_envs: int | None = None) -> EnvConfig:
        return env_config(self.env, terrains=self.terrains, num_envs=num_envs or self.num_envs,
                          obs_groups=EXPERT_ENV_OBS, seed=self.seed)
