"""Record stage config (torch-free: the orchestrator validates pipelines with it)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator, model_validator

from sim.config import EnvConfig
from sim.layout import EXPERT_OBS, GROUPS, STUDENT_OBS
from stages.base import Input, StageConfig
from stages.rl_config import TERRAIN_GROUP
from stages.settings import EnvOverrides, env_config


class RecordConfig(StageConfig):
    """Expert roll-outs in the student's env: the student's observations (depth included), each env's terrain expert's
    action as the label, episode ends and terrain ids, kept as fixed-length sequences (a `dataset` artifact)."""

    INPUTS = {"experts": Input("many", ("expert",))}
    OUTPUT = "dataset"
    REPLACED = ("terrains",)

    terrains: dict[str, float] | None = Field(
        None, description="terrain mix of the world; default: every expert's terrains, equal fractions")
    num_envs: int = Field(64, ge=1, le=65_536, description="envs recording side by side (at most 2^16, as distill)")
    sequence_length: int = Field(
        24, ge=1, le=10_000, description="steps per stored sequence: the longest truncated-BPTT window a student can "
        "learn from it (distill's gradient_length must divide it)")
    sequences_per_env: int = Field(
        8, ge=1, le=1_000_000, description="consecutive sequences each env records: num_envs x sequence_length x "
        "sequences_per_env steps in all")
    action_noise_std: float = Field(
        0.2, ge=0.0, description="sigma of the Gaussian noise on the experts' actions while recording (the paper "
        "collects with noise, so the data covers states off the experts' own paths); the labels stay noise-free; "
        "0: the experts' mean actions")
    obs_groups: tuple[str, ...] = Field(
        STUDENT_OBS, description="the observation groups stored: the student's (add the group a student "
        "reconstructs, e.g. elevation_fine)")
    depth_dtype: Literal["uint8", "float16"] = Field(
        "uint8", description="depth storage: uint8 at env.depth_noise.max_depth / 255 m per count (needs the noise "
        "model's clip), or float16")
    shard_sequences: int = Field(256, ge=1, description="sequences per shard file")
    env: EnvOverrides = Field(default_factory=EnvOverrides, description="EnvConfig overrides, as the distill "
                              "stage's: a dataset is used by a student reading the same observation settings")

    @field_validator("obs_groups")
    @classmethod
    def _groups(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        unknown = [g for g in v if g not in GROUPS]
        if unknown or not v:
            raise ValueError(f"obs_groups: {unknown or 'none'} given; choose from {sorted(GROUPS)}")
        if TERRAIN_GROUP in v:
            raise ValueError(f"obs_groups: {TERRAIN_GROUP!r} is always stored, as its own array")
        return tuple(dict.fromkeys(v))

    @model_validator(mode="after")
    def _valid_env(self) -> "RecordConfig":
        if "depth" in self.obs_groups and self.depth_dtype == "uint8" and not self.env.depth_noise.clip:
            raise ValueError("depth_dtype uint8 stores depth up to env.depth_noise.max_depth: it needs "
                             "env.depth_noise.clip true (or depth_dtype float16)")
        return self

    def env_config(self, terrains: dict[str, float], expert_obs: tuple[str, ...] = ()) -> EnvConfig:
        """The stored groups, the experts' (elevation; `expert_obs`: the groups they read beyond it) and terrain_id,
        which routes each env to its expert."""
        groups = tuple(dict.fromkeys(self.obs_groups + EXPERT_OBS + tuple(expert_obs) + (TERRAIN_GROUP,)))
        return env_config(self.env, terrains=terrains, num_envs=self.num_envs, obs_groups=groups, seed=self.seed)
