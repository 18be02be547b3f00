"""Torch-free settings shared by stage configs, so a pipeline validates without importing torch or MuJoCo."""

from __future__ import annotations

import copy
from typing import Any, ClassVar, Literal

from pydantic import Field, PrivateAttr, ValidationError, create_model, field_validator, model_serializer, \
    model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from sim.config import EnvConfig, FrozenModel
from sim.variants import ROBOT_FIELD, VariantError, with_variant

# EnvConfig fields a stage sets itself, not its `env:` block: name -> why
STAGE_OWNED = dict.fromkeys(("terrains", "num_envs", "obs_groups", "seed"),
                            "set by the stage; set it at the stage's top level instead")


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
    # costs without symmetry (stages.ppo), but in a four-seed A/B it ended 0.45 against 0.64 training success,
    # so the default mirrors all of it
    symmetry_fraction: float = Field(1.0, gt=0, le=1)
    # rsl_rl's bf16 autocast of the update (the collection stays fp32): ~2x faster matmuls on a CPU with AVX-512
    # BF16; the action means are rounded to bf16, so the first epoch's PPO ratios are 1 +- ~1 %. "auto": on where
    # the CPU has bf16 dot products (stages.rl_config.cpu_has_bf16); an artifact's runner config records the choice.
    # Off by default: in a four-seed A/B it ended 0.53 against 0.64 training success
    mixed_precision: bool | Literal["auto"] = False

    @field_validator("symmetry_fraction")
    @classmethod
    def _fraction(cls, v: float) -> float:
        if not (v == 1.0 or v <= 0.5):
            raise ValueError(f"symmetry_fraction must be 1 or at most 0.5, got {v}")
        return v


class _Overrides(FrozenModel):
    """A partial EnvConfig: EnvConfig's fields (less the stage's own), each with EnvConfig's type, checks and
    default, validated when the pipeline loads. It records what the pipeline set, as written: that is what it
    serializes to, so a stage's config (and its content key) holds the env settings the pipeline gave, not EnvConfig's
    defaults, and an integer written as 150 stays 150. A named robot variant (`robot:`) records the fields it fixes,
    not its name (sim/variants.py)."""

    OWNED: ClassVar[dict[str, str]] = {}
    _given: dict[str, Any] = PrivateAttr(default_factory=dict)

    @model_validator(mode="wrap")
    @classmethod
    def _keep_given(cls, data: Any, handler: Any) -> "_Overrides":
        if not isinstance(data, dict):
            return handler(data)
        given = {k: v for k, v in data.items() if k != ROBOT_FIELD}
        if ROBOT_FIELD in data:  # the variant's fields, as if written out: its name leaves content keys as they were
            try:
                given = with_variant(given, data[ROBOT_FIELD])
            except VariantError as e:
                raise ValidationError.from_exception_data(cls.__name__, [InitErrorDetails(
                    type=PydanticCustomError("robot_variant", str(e)), loc=(e.field,),
                    input=data.get(e.field, data[ROBOT_FIELD]))]) from None
        # a field the variant fixes counts too: a robot variant sets the robot, not what a stage decides
        owned = [InitErrorDetails(type=PydanticCustomError("stage_owned", reason), loc=(name,), input=given[name])
                 for name, reason in cls.OWNED.items() if name in given]
        if owned:  # one error per field, at the field: `pipeline plan` names env.<field> and its line
            raise ValidationError.from_exception_data(cls.__name__, owned)
        model = handler({**given, **({ROBOT_FIELD: data[ROBOT_FIELD]} if ROBOT_FIELD in data else {})})
        model._given = copy.deepcopy(given)
        return model

    @model_serializer(mode="plain")
    def _as_given(self) -> dict[str, Any]:
        return copy.deepcopy(self._given)

    def given(self) -> dict[str, Any]:
        """The settings the pipeline set, as it wrote them."""
        return copy.deepcopy(self._given)

    def with_values(self, **values: Any) -> "_Overrides":
        """These overrides with `values` set too (validated)."""
        return type(self).model_validate({**self._given, **values})


def env_overrides(name: str, owned: dict[str, str], doc: str, module: str = __name__) -> type[_Overrides]:
    """A partial EnvConfig without the fields in `owned` (name -> why a stage's `env:` may not set it), made from
    EnvConfig's own fields so no field is listed twice; `module` is where it is bound to `name` (pickling finds it
    there: configs travel to worker processes)."""
    fields = {k: (f.annotation, copy.copy(f)) for k, f in EnvConfig.model_fields.items() if k not in owned}
    model = create_model(name, __base__=_Overrides, __doc__=doc, __module__=module, **fields)
    model.OWNED = dict(owned)
    return model


EnvOverrides = env_overrides("EnvOverrides", STAGE_OWNED, "The `env:` of a simulating stage: any EnvConfig field but "
                             "those the stage sets itself (terrains, num_envs, obs_groups, seed), each defaulting to "
                             "EnvConfig's.")


def takes_env(config_cls: type) -> bool:
    """Whether a stage config has an `env:` of EnvConfig fields: a simulating stage's, which a pipeline's `robot:`
    reaches."""
    field = getattr(config_cls, "model_fields", {}).get("env")
    return field is not None and isinstance(field.annotation, type) and issubclass(field.annotation, _Overrides)


def env_config(env: _Overrides, **stage: Any) -> EnvConfig:
    """The env a stage runs: the settings its `env:` set, typed, and what the stage itself decides (terrains, num_envs,
    obs_groups, seed, ...)."""
    return EnvConfig(**{k: getattr(env, k) for k in env.model_fields_set}, **stage)
