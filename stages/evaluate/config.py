"""Evaluate stage config (torch-free: the orchestrator validates pipelines with it)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from sim.config import PAPER_REWARDS, EnvConfig
from registry.contract import POLICY_ARTIFACT_KINDS
from stages.base import Input, StageConfig
from stages.limits import EPISODES_BOUND, MAX_EPISODES, MAX_NUM_ENVS, NUM_ENVS_BOUND
from stages.evaluate.courses import default_tiles, grid_shape
from stages.settings import STAGE_OWNED, env_config, env_overrides

_FIXED = "fixed by the evaluate stage (tiles at `difficulty`, no curriculum, no rewards)"
EvaluateEnvOverrides = env_overrides(
    "EvaluateEnvOverrides", {**STAGE_OWNED, "num_cols": "the evaluate stage sets it from `tiles`",
                             **dict.fromkeys(("num_rows", "difficulty_range", "difficulty_ranges", "curriculum",
                                              "initial_max_row", "rewards"), _FIXED)},
    "The `env:` of an evaluation: EnvConfig's fields but the tiles, difficulty, curriculum and rewards it fixes.",
    __name__)


class EvaluateConfig(StageConfig):
    """Success rate S_L of each input policy on each terrain at a fixed difficulty: the paper's Table 3."""

    INPUTS = {"policies": Input("many", POLICY_ARTIFACT_KINDS)}
    OUTPUT = "evaluation"

    terrains: list[str] = Field(min_length=1)
    difficulty: float = Field(0.9, ge=0.0, le=1.0)
    # terrains trained on a narrower range (laptop-scale experts) are judged at the top of it; it may name terrains
    # a stage does not evaluate, so a pipeline's defaults can hold every terrain's
    terrain_difficulty: dict[str, Annotated[float, Field(ge=0.0, le=1.0)]] = Field(default_factory=dict)
    episodes: int = Field(1000, ge=1, le=MAX_EPISODES, description="roll-outs per (policy, terrain); " + EPISODES_BOUND)
    # Each tile is one random draw of its terrain (the walk course runs stairs-first or ramp-first, stones and gaps
    # move): every roll-out runs on a course of its own (stages.evaluate.courses), from min(episodes, 100) tiles
    tiles: int | None = Field(None, ge=1, le=10_000, description="tiles of each terrain at its difficulty the "
                              "roll-outs' courses are drawn from (default min(episodes, 100)); at most 10 000: a "
                              "near-square world of at most 100 x 100 tiles (env.num_rows' bound: memory)")
    num_envs: int = Field(64, ge=1, le=MAX_NUM_ENVS, description="envs per policy (capped at `episodes`): its slice "
                          "of a shared env; " + NUM_ENVS_BOUND)
    max_envs: int = Field(1024, ge=1, le=MAX_NUM_ENVS, description="most envs in one simulation; policies that read "
                          "the same observations share one, in turns when their slices do not fit together; = "
                          "num_envs: one policy per turn, cells independent of the other policies "
                          "(stages.evaluate.runner); " + NUM_ENVS_BOUND)
    workers: int = Field(2, ge=1, description="simulations stepped at once (threads sharing the stage's cores)")
    env: EvaluateEnvOverrides = Field(default_factory=EvaluateEnvOverrides,
                                      description="EnvConfig overrides (noise, terminations, ...)")
    # the paper's success rates are of the deterministic policy; "sampled" draws from its Gaussian instead (seeded),
    # the check for a policy that relies on its exploration noise (a jump expert measured 94 % sampled against 0 % with its mean)
    actions: Literal["mean", "sampled"] = "mean"

    @field_validator("terrains")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError(f"terrains lists a terrain twice: {v}")
        return v

    def difficulty_of(self, terrain: str) -> float:
        return self.terrain_difficulty.get(terrain, self.difficulty)

    @property
    def num_tiles(self) -> int:
        return self.tiles or default_tiles(self.episodes)

    @property
    def envs_per_policy(self) -> int:
        # no more envs than roll-outs: every env finishes at least one episode, so extra envs only add work
        return min(self.num_envs, self.episodes)

    @property
    def policies_per_env(self) -> int:
        return max(1, self.max_envs // self.envs_per_policy)

    def env_config(self, terrain: str, obs_groups: tuple[str, ...], num_envs: int | None = None,
                   nthread: int | None = None) -> EnvConfig:
        """One terrain, a grid of `num_tiles` tiles at the evaluation difficulty, curriculum off;
        `num_envs` defaults to one policy's slice, `nthread` (unless `env.nthread` is set) to MuJoCo's default."""
        d = self.difficulty_of(terrain)
        # S_L is all an evaluation reads: no reward term is computed (zero weights are skipped)
        rows, cols = grid_shape(self.num_tiles)
        fixed = {"num_rows": rows, "num_cols": cols, "difficulty_range": (d, d), "curriculum": False,
                 "initial_max_row": 0, "rewards": {"weights": dict.fromkeys(PAPER_REWARDS, 0.0)}}
        if nthread is not None and "nthread" not in self.env.model_fields_set:
            fixed["nthread"] = nthread
        return env_config(self.env, **fixed, terrains={terrain: 1.0}, num_envs=num_envs or self.envs_per_policy,
                          obs_groups=obs_groups or EnvConfig.model_fields["obs_groups"].default, seed=self.seed)
