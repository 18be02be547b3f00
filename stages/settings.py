"""Torch-free settings shared by stage configs, so a pipeline validates without importing torch or MuJoCo."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, field_validator

from sim.config import EnvConfig, FrozenModel

# Set by the stage, not by the user's `env:` block.
_STAGE_OWNED = ("terrains", "num_envs", "obs_groups", "seed")


class PPOSettings(FrozenModel):
    """rsl_rl PPO hyper-parameters (legged_gym's defaults)."""

    num_steps_per_env: int = Field(24, ge=1)
    learning_rate: float = Field(1e-3, gt=0)
    schedule: str = "adaptive"
    desired_kl: float = 0.01
    num_learning_epochs: int = Field(5, ge=1)
    num_mini_batches: int = Field(4, ge=1)
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.005
    max_grad_norm: float = 1.0
    init_std: float = 1.0
    actor_hidden_dims: tuple[int, ...] = (512, 256, 128)
    critic_hidden_dims: tuple[int, ...] = (512, 256, 128)
    symmetry: bool = True  # the left-right mirror (Mittal et al. 2024), as augmentation and/or a mirror loss
    # rsl_rl's augmentation reuses each sample's old log-probability for its mirror image, i.e. assumes the policy
    # is already symmetric; with a small action std an asymmetric (e.g. freshly initialised) policy then gets
    # ratios far from 1 on half the batch. The mirror loss has no such assumption.
    symmetry_augmentation: bool = True
    mirror_loss_coeff: float = Field(0.0, ge=0)
    # mirror only this share of each mini-batch (<= 0.5; 1: all of it, rsl_rl's): at 0.5 the update costs what it
    # costs without symmetry (stages.ppo), but in a four-seed A/B it ended 0.45 against 0.64 training success
    # (docs/results.md), so the default mirrors all of it
    symmetry_fraction: float = Field(1.0, gt=0, le=1)
    # rsl_rl's bf16 autocast of the update (the collection stays fp32): ~2x faster matmuls on a CPU with AVX-512
    # BF16; the action means are rounded to bf16, so the first epoch's PPO ratios are 1 +- ~1 %. "auto": on where
    # the CPU has bf16 dot products (stages.rl_config.cpu_has_bf16); an artifact's runner config records the choice.
    # Off by default: in a four-seed A/B it ended 0.53 against 0.64 training success (docs/results.md)
    mixed_precision: bool | Literal["auto"] = False

    @field_validator("symmetry_fraction")
    @classmethod
    def _fraction(cls, v: float) -> float:
        if not (v == 1.0 or v <= 0.5):
            raise ValueError(f"symmetry_fraction must be 1 or at most 0.5, got {v}")
        return v


def env_config(env: dict[str, Any], *, terrains: dict[str, float], num_envs: int, obs_groups: tuple[str, ...],
               seed: int) -> EnvConfig:
    """Merge a stage's `env:` overrides with what the stage itself decides."""
    owned = sorted(set(env) & set(_STAGE_OWNED))
    if owned:
        raise ValueError(f"env.{owned[0]} is set by the stage; set it at the stage's top level instead")
    return EnvConfig(**env, terrains=terrains, num_envs=num_envs, obs_groups=obs_groups, seed=seed)
