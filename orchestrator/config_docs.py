"""docs/config.md: the reference of every stage kind's config, generated from the pydantic models themselves —
each field's type (with its bounds), default and description, then every nested settings model once. Nothing here
names a field or a kind: a new field, kind or nested model shows up on the next `parkour config-docs`, and
tests/test_config_docs.py fails while the committed file is out of date."""

from __future__ import annotations

import inspect
import json
import re
import types
import typing
from pathlib import Path
from typing import Any

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

OUT = Path(__file__).resolve().parents[1] / "docs" / "config.md"
COMMAND = "parkour config-docs --out docs/config.md"

_BOUNDS = ((annotated_types.Ge, "ge", "≥"), (annotated_types.Gt, "gt", ">"), (annotated_types.Le, "le", "≤"),
           (annotated_types.Lt, "lt", "<"), (annotated_types.MinLen, "min_length", "length ≥"),
           (annotated_types.MaxLen, "max_length", "length ≤"))


def _cell(text: str) -> str:
    """Text fit for one Markdown table cell: one line, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _models_in(tp: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation names, at any depth (`PPOSettings | None`, `dict[str, Reward]`)."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    return [m for a in typing.get_args(tp) for m in _models_in(a)]


class _Names:
    """Each nested model's heading and anchor; a name two models share is qualified by its module."""

    def __init__(self, models: list[type[BaseModel]]):
        count: dict[str, int] = {}
        for m in models:
            count[m.__name__] = count.get(m.__name__, 0) + 1
        self.heading = {m: m.__name__ if count[m.__name__] == 1 else f"{m.__name__} ({m.__module__})" for m in models}

    def link(self, model: type[BaseModel]) -> str:
        heading = self.heading[model]
        return f"[{model.__name__}](#{re.sub(r'[^a-z0-9 _-]', '', heading.lower()).replace(' ', '-')})"


def type_name(tp: Any, names: _Names) -> str:
    """An annotation as a reader of YAML needs it: `int`, `float | None`, `dict[str, float]`, `"mean" | "sampled"`,
    a nested model as a link to its own table."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is type(None):
        return "None"
    if tp is Any:
        return "any"
    if origin is typing.Annotated:
        inner = type_name(args[0], names)
        bounds = _bounds([a for a in args[1:] if not isinstance(a, str)])
        return f"{inner} ({bounds})" if bounds else inner
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(a, names) for a in args)
    if origin is typing.Literal:
        return " | ".join(json.dumps(a) for a in args)
    if origin is not None:
        inner = [("..." if a is Ellipsis else type_name(a, names)) for a in args]
        return f"{getattr(origin, '__name__', str(origin))}[{', '.join(inner)}]" if inner else origin.__name__
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return names.link(tp)
    return tp.__name__ if isinstance(tp, type) else str(tp).replace("typing.", "")


def _bounds(metadata: list[Any]) -> str:
    """`≥ 1, ≤ 65536` from a field's constraints (annotated_types objects, or a FieldInfo's metadata)."""
    out = []
    for item in metadata:
        for cls, attr, sign in _BOUNDS:
            if isinstance(item, cls):
                out.append(f"{sign} {getattr(item, attr)}")
        if isinstance(item, FieldInfo):
            out.append(_bounds(item.metadata))
    return ", ".join(o for o in out if o)


def _value(v: Any) -> str:
    """A default as YAML would write it (JSON is YAML), in a code span."""
    try:
        text = json.dumps(v, default=str)
    except (TypeError, ValueError):
        text = repr(v)
    return f"`{text}`"


def default_text(field: FieldInfo, names: _Names) -> str:
    """`required`, the default value, or for a nested model its link and the fields this default sets otherwise."""
    if field.is_required():
        return "required"
    value = field.get_default(call_default_factory=True)
    if not isinstance(value, BaseModel):
        return _value(value)
    try:
        plain = type(value)().model_dump(mode="json")
    except ValueError:  # a model with required fields: every value is this default's own
        plain = {}
    own = {k: v for k, v in value.model_dump(mode="json").items() if plain.get(k, object()) != v}
    changed = ", ".join(f"{k}: {json.dumps(v)}" for k, v in own.items())
    return f"{names.link(type(value))} defaults" + (f", except `{changed}`" if changed else "")


def model_table(model: type[BaseModel], names: _Names) -> list[str]:
    """The field | type | default | description table of one model, in declaration order."""
    rows = ["| field | type | default | description |", "|---|---|---|---|"]
    for name, field in model.model_fields.items():
        typ = type_name(field.annotation, names)
        bounds = _bounds(field.metadata)
        rows.append(f"| `{name}` | {_cell(typ + (f' ({bounds})' if bounds else ''))} | "
                    f"{_cell(default_text(field, names))} | {_cell(field.description or '')} |")
    return rows


def _doc(model: type) -> str:
    """The first paragraph of a model's own docstring (not an inherited one)."""
    own = model.__dict__.get("__doc__") or ""
    return " ".join(inspect.cleandoc(own).split("\n\n")[0].split())


def _source(model: type) -> str:
    return model.__module__.replace(".", "/") + ".py"


def _inputs_line(cls: type) -> str:
    """`Inputs: experts (many; expert), start (optional). Output: foundation.` from what the kind declares."""
    declared = getattr(cls, "INPUTS", None)
    parts = []
    for name, spec in (declared or {}).items():
        accepts = ", ".join(getattr(spec, "accepts", ()) or ())
        parts.append(f"`{name}` ({getattr(spec, 'arity', spec)}{'; ' + accepts if accepts else ''})")
    text = "Inputs: " + (", ".join(parts) if parts else "none" if declared is not None else "any (checked at run time)")
    output = getattr(cls, "OUTPUT", None)
    return text + (f". Output: {output}." if output else ".")


def _nested(roots: list[type[BaseModel]]) -> list[type[BaseModel]]:
    """Every model reachable from the kinds' configs through their fields, each once, in the order first met."""
    seen: dict[type[BaseModel], None] = {}
    todo = list(roots)
    while todo:
        model = todo.pop(0)
        for field in model.model_fields.values():
            for m in _models_in(field.annotation):
                if m not in seen and m not in roots:
                    seen[m] = None
                    todo.append(m)
    return list(seen)


def product_kinds() -> dict[str, type[BaseModel]]:
    """{kind: config class} of the kinds the product ships (`stages.base.STAGE_KINDS` whose stage and config both
    live in stages/), sorted: a plugin's or a test's kind is not the product's reference."""
    from stages.base import STAGE_KINDS, config_class

    def home(target: Any) -> str:  # "module:Class", or a class
        return target if isinstance(target, str) else getattr(target, "__module__", "")

    def shipped(entry: Any) -> bool:
        return all(home(t).split(".")[0] == "stages" for t in (entry if isinstance(entry, tuple) else (entry,)))

    return {kind: config_class(kind) for kind in sorted(STAGE_KINDS) if shipped(STAGE_KINDS[kind])}


def render(kinds: dict[str, type[BaseModel]] | None = None) -> str:
    """docs/config.md's text: for `kinds` ({kind: config class}; default: the product's), then their nested models."""
    kinds = product_kinds() if kinds is None else kinds
    nested = _nested(list(kinds.values()))
    names = _Names(nested)
    out = ["# Config reference", "",
           f"Generated by `{COMMAND}` from the pydantic models of every stage kind's config; "
           "tests/test_config_docs.py fails when this file is out of date. A pipeline's `stages.<id>.config` and "
           "`defaults.<kind>` take these fields; an unknown field is an error naming its file and line.", "",
           "Stage kinds: " + " · ".join(f"[{k}](#{k})" for k in kinds), ""]
    for kind, cls in kinds.items():
        out += [f"## {kind}", "", f"`{cls.__name__}` ({_source(cls)}): {_doc(cls)}".rstrip(": "), "",
                _inputs_line(cls), "", *model_table(cls, names), ""]
    if nested:
        out += ["## Nested settings", "", "Models the configs above hold (a mapping in YAML), each listed once.", ""]
        for model in nested:
            out += [f"### {names.heading[model]}", "", f"`{model.__name__}` ({_source(model)}): {_doc(model)}"
                    .rstrip(": "), "", *model_table(model, names), ""]
    return "\n".join(out).rstrip("\n") + "\n"


def write(out: Path = OUT) -> bool:
    """Write the reference to `out`; True when that changed the file."""
    text = render()
    if out.is_file() and out.read_text() == text:
        return False
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return True
