"""Shared settings for a family of pipelines: `include:` names profile files whose `defaults` go under the pipeline's.

    include: profiles/laptop.yaml        # or a list; relative to the including file
    defaults:
      distill: {env: {num_rows: 5}}      # merged over the profile's distill defaults, key by key

A profile is a YAML file with `defaults:` (per stage kind, as in a pipeline), a `robot:` (the robot variant of every
simulating stage, as in a pipeline) and optionally its own `include:`. Later includes override earlier ones and the
pipeline overrides them all; nested mappings merge key by key, except the fields a kind replaces whole
(`StageConfig.REPLACED`, e.g. a terrain mix). The merge happens before validation, on the parsed document, and every
merged value keeps the file and line it came from: an error in a value a profile set names the profile's file and
line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from orchestrator.errors import PipelineError, dotted
from orchestrator.yamlsrc import YamlDoc, load_yaml
from stages.base import STAGE_KINDS, config_class

INCLUDE = "include"
SETTINGS = ("robot",)  # pipeline-wide settings a profile may give, besides `defaults`


def merge(base: dict, over: dict, replaced: tuple[str, ...] = ()) -> dict:
    """`over` merged into `base`, nested dicts key by key, except the top-level keys in `replaced`: those take
    `over`'s value whole."""
    out = dict(base)
    for k, v in over.items():
        deep = isinstance(v, dict) and isinstance(out.get(k), dict) and k not in replaced
        out[k] = merge(out[k], v) if deep else v
    return out


def replaced_fields(kind: str) -> tuple[str, ...]:
    """The config fields a kind's stage value replaces whole (`StageConfig.REPLACED`); () for a kind not known yet."""
    try:
        return tuple(getattr(config_class(kind), "REPLACED", ())) if kind in STAGE_KINDS else ()
    except (ImportError, AttributeError):
        return ()


def _merge_kinds(base: dict, over: dict, replaced: Callable[[str], tuple[str, ...]]) -> dict:
    """Per-kind defaults `over` merged into `base`."""
    return {k: merge(base.get(k, {}), over.get(k, {}), replaced(k)) for k in dict.fromkeys([*base, *over])}


@dataclass
class IncludedDoc(YamlDoc):
    """A pipeline document with its profiles merged in; `origins` maps the paths a profile set to that file."""

    origins: dict[tuple, str] = field(default_factory=dict)

    def _nearest(self, path: tuple) -> tuple:
        path = tuple(path)
        while path and path not in self.lines:
            path = path[:-1]
        return path

    def file_of(self, path: tuple) -> str:
        return self.origins.get(self._nearest(path), self.file)

    def error(self, path: tuple, message: str, field_name: str | None = None) -> PipelineError:
        return PipelineError(message, self.file_of(path), self.line(path), dotted(path) if field_name is None
                             else field_name)


def _include_list(doc: YamlDoc) -> list[tuple[tuple, str]]:
    value = doc.data.get(INCLUDE)
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not all(isinstance(v, str) and v.strip() for v in items):
        raise doc.error((INCLUDE,), "include: a profile file or a list of them (paths relative to this file)")
    return [((INCLUDE,) if isinstance(value, str) else (INCLUDE, i), v) for i, v in enumerate(items)]


def _profile_defaults(doc: YamlDoc, stack: tuple[str, ...], replaced) -> tuple[dict, dict[tuple, tuple[str, int]]]:
    """The defaults (and SETTINGS) a profile with its own includes contributes, and where each of their paths was
    written."""
    allowed = {INCLUDE, "defaults", *SETTINGS}
    if not isinstance(doc.data, dict) or set(doc.data) - allowed:
        extra = sorted(set(doc.data) - allowed) if isinstance(doc.data, dict) else []
        where = (extra[0],) if extra else ()
        raise doc.error(where, "a profile holds `defaults:`, `robot:` (and `include:`) only", dotted(where) or "")
    defaults = doc.data.get("defaults") or {}
    if not isinstance(defaults, dict) or not all(isinstance(v, dict) for v in defaults.values()):
        raise doc.error(("defaults",), "defaults: a mapping of stage kind -> settings")
    merged, where = _included(doc, stack, replaced)
    own = {p: (doc.file, line) for p, line in doc.lines.items() if p[:1] in (("defaults",), *((k,) for k in SETTINGS))}
    return {**_merge_kinds(_kinds(merged), defaults, replaced), **_settings(merged), **_settings(doc.data)}, \
        {**where, **own}


def _kinds(merged: dict) -> dict:
    """The per-kind defaults of merged profile settings."""
    return {k: v for k, v in merged.items() if k not in SETTINGS}


def _settings(data: dict) -> dict:
    """The SETTINGS `data` gives."""
    return {k: data[k] for k in SETTINGS if k in data}


def _included(doc: YamlDoc, stack: tuple[str, ...], replaced) -> tuple[dict, dict[tuple, tuple[str, int]]]:
    """The merged defaults of the profiles `doc` includes, in order, and where their paths were written."""
    if not isinstance(doc.data, dict) or INCLUDE not in doc.data:
        return {}, {}
    base = Path(doc.file).parent if Path(doc.file).is_file() else Path.cwd()
    merged: dict[str, dict] = {}
    where: dict[tuple, tuple[str, int]] = {}
    for path, rel in _include_list(doc):
        target = (base / rel).resolve()
        if str(target) in stack:
            raise doc.error(path, f"include cycle: {' -> '.join((*stack, str(target)))}")
        if not target.is_file():
            raise doc.error(path, f"include: no profile file {rel!r} (looked for {target})")
        defaults, spots = _profile_defaults(load_yaml(target), (*stack, str(target)), replaced)
        merged = {**_merge_kinds(_kinds(merged), _kinds(defaults), replaced), **_settings(merged),
                  **_settings(defaults)}
        where.update(spots)
    return merged, where


def apply_includes(doc: YamlDoc, replaced: Callable[[str], tuple[str, ...]] = replaced_fields) -> YamlDoc:
    """`doc` with its profiles' defaults merged under its own and `include` removed; `doc` itself if it has none."""
    if not isinstance(doc.data, dict) or INCLUDE not in doc.data:
        return doc
    profile, where = _included(doc, (str(Path(doc.file).resolve()),), replaced)
    data = {**_settings(profile), **{k: v for k, v in doc.data.items() if k != INCLUDE}}
    own = data.get("defaults") or {}
    if isinstance(own, dict) and all(isinstance(v, dict) for v in own.values()):  # else the schema says what is wrong
        data["defaults"] = _merge_kinds(_kinds(profile), own, replaced)
    lines = {p: line for p, (_, line) in where.items()}
    lines.update({p: line for p, line in doc.lines.items() if p[:1] != (INCLUDE,)})
    origins = {p: file for p, (file, _) in where.items() if p not in doc.lines}
    return IncludedDoc(file=doc.file, text=doc.text, data=data, lines=lines, node=doc.node, origins=origins)
