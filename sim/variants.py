"""Named robot variants: ANYmal D plus the env fields a variant fixes, defined as data in sim/robots.yaml.

A pipeline names its robot once (`robot: anymal_d_laptop`, or a stage's `env.robot`); loading expands the name into
the fields it fixes, so a stage's config (and its content key) holds the same values as a pipeline that wrote them
out. The name is a function of those values (`variant_of`): every policy records it (`infos["policy"]["actuation"]
["robot"]`), and a stage refuses a policy trained on another variant. Adding a variant is an entry in robots.yaml.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Mapping

import yaml
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from sim.robot import ANYMAL_D

VARIANTS_FILE = Path(__file__).with_name("robots.yaml")
ROBOT_FIELD = "robot"  # the EnvConfig field (and pipeline key) that names a variant


class RobotVariant(BaseModel):
    """A robot a pipeline names: ANYmal D with some env fields fixed to these values."""

    model_config = ConfigDict(frozen=True, extra="forbid", use_attribute_docstrings=True)

    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    """What pipelines write (`robot: <name>`) and policies record; the key of its robots.yaml entry."""

    summary: str = ""
    """What the variant is and why its values, for whoever picks one; part of no key."""

    fixes: dict[str, Any] = Field(default_factory=dict)
    """EnvConfig field -> value. A stage on this variant takes these values; setting one of them to another value is
    an error naming the field and the variant. Fields it leaves out keep the stage's own or EnvConfig's default."""


class VariantError(ValueError):
    """A bad variant name or a value that contradicts the variant; `field` is the env field to point at."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


def _plain(value: Any) -> Any:
    """Tuples as lists, recursively: a value read from YAML equals its validated (tuple) form."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _field_adapter(name: str) -> TypeAdapter:
    from sim.config import EnvConfig  # sim.config imports this module

    field = EnvConfig.model_fields[name]
    return TypeAdapter(Annotated[(field.annotation, *field.metadata)] if field.metadata else field.annotation)


@lru_cache(maxsize=None)
def robot_variants(path: Path = VARIANTS_FILE) -> dict[str, RobotVariant]:
    """The variants in `path` by name, after the base robot (ANYmal D as EnvConfig's fields set it, fixing
    nothing); each fixed value is checked against its EnvConfig field, naming the file."""
    from sim.config import EnvConfig

    raw = yaml.safe_load(path.read_text()) or {}
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: a mapping of variant name -> {{summary, fixes}}")
    out = {ANYMAL_D: RobotVariant(name=ANYMAL_D, summary="ANYmal D as the env fields set it")}
    for name, spec in raw.items():
        if name in out:
            raise ValueError(f"{path}: robot variant {name!r} defined twice (or named like the base robot)")
        try:
            variant = RobotVariant(name=name, **(spec or {}))
            for field, value in variant.fixes.items():
                if field not in EnvConfig.model_fields or field == ROBOT_FIELD:
                    raise ValueError(f"fixes.{field}: not an EnvConfig field")
                _field_adapter(field).validate_python(value)
        except (ValidationError, ValueError, TypeError) as e:
            raise ValueError(f"{path}: robot variant {name!r}: {' '.join(str(e).split())}") from None
        out[name] = variant
    return out


def variant_of(values: Mapping[str, Any]) -> str:
    """The variant an env's values are: the one whose fixed values they all have, the one fixing the most fields
    where several do (file order on a tie), the base robot where none does. A field missing from `values` counts
    at EnvConfig's default."""
    from sim.config import EnvConfig

    def has(field: str, value: Any) -> bool:
        got = values[field] if field in values else EnvConfig.model_fields[field].get_default(
            call_default_factory=True)
        return _plain(got) == _plain(value)

    best = ANYMAL_D, -1
    for variant in robot_variants().values():
        if len(variant.fixes) > best[1] and all(has(k, v) for k, v in variant.fixes.items()):
            best = variant.name, len(variant.fixes)
    return best[0]


def known_variant(name: Any) -> RobotVariant:
    """The variant called `name`; a VariantError naming the known ones for any other name."""
    variants = robot_variants()
    if not isinstance(name, str) or name not in variants:
        raise VariantError(ROBOT_FIELD, f"unknown robot variant {name!r}; known: {', '.join(variants)} "
                                        "(defined in sim/robots.yaml)")
    return variants[name]


def with_variant(data: Mapping[str, Any], name: Any) -> dict[str, Any]:
    """`data` (env fields, without the name) with variant `name`'s fixed fields added; a VariantError for an unknown
    name, a value of `data` that contradicts the variant, or values that make them another variant."""
    variant = known_variant(name)
    for field, value in variant.fixes.items():
        if field in data and _plain(data[field]) != _plain(value):
            raise VariantError(field, f"robot {name} fixes {field} at {value!r}, got {data[field]!r}; name "
                                      "another robot variant (sim/robots.yaml) for other values")
    out = {**variant.fixes, **data}  # a value written out as well stays as written, so its key does not move
    if (actual := variant_of(out)) != name:
        raise VariantError(ROBOT_FIELD, f"robot {name}: these env values are robot variant {actual!r}, which fixes "
                                        "more of them; name that one")
    return out
