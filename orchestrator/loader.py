"""Load and check a pipeline: schema, per-kind configs, input references, DAG. Every error is one line naming the file,
the line and the field path; loading never writes anything."""

from __future__ import annotations

import importlib
import math
import os
import re
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from orchestrator.comparisons import check_comparisons
from orchestrator.errors import PipelineError, dotted
from orchestrator.expand import expand
from orchestrator.keys import terrain_fingerprint, terrain_names
from orchestrator.profiles import apply_includes, merge as _merge
from orchestrator.schema import STAGE_ID_PATTERN, InputRef, Pipeline, PipelineSpec, Stage, StageRef
from orchestrator.yamlsrc import YamlDoc, load_yaml, parse_yaml
from registry.refs import parse_ref
from stages.base import STAGE_KINDS, Input, config_class, declared_inputs, input_kind_error
from stages.settings import takes_env

_STAGE_REF = re.compile(r"^\$\{(?P<id>[^}]*)\}$")


def load_plugins() -> None:
    """Import the modules named in `$PARKOUR_PLUGINS` (comma-separated); they call `register_stage_kind`."""
    for name in filter(None, (m.strip() for m in os.environ.get("PARKOUR_PLUGINS", "").split(","))):
        try:
            importlib.import_module(name)
        except Exception as e:  # noqa: BLE001 — any import failure is a one-line user error
            raise PipelineError(f"cannot import plugin {name!r}: {type(e).__name__}: {e}", "PARKOUR_PLUGINS") from None


def _trim(path: tuple, data: Any) -> tuple[tuple, str | None]:
    """Cut a pydantic loc down to what exists in the document (union branch names are not fields)."""
    out, cur = [], data
    for i, p in enumerate(path):
        if isinstance(cur, dict) and p in cur:
            cur = cur[p]
        elif isinstance(cur, list) and isinstance(p, int) and p < len(cur):
            cur = cur[p]
        else:
            return tuple(out), (p if i == len(path) - 1 and isinstance(p, str) else None)
        out.append(p)
    return tuple(out), None


def _validation_error(doc: YamlDoc, err: ValidationError, prefix: tuple, data: Any) -> PipelineError:
    e = err.errors()[0]
    path, missing = _trim(tuple(e["loc"]), data)
    full = (*prefix, *path)
    msg = e["msg"]
    if missing and e["type"] == "missing":
        full_field = (*full, missing)
    else:
        full_field = full
        if not isinstance(e.get("input"), (dict, list)) and e["type"] != "extra_forbidden":
            msg += f" (got {e.get('input')!r})"
    more = len(err.errors()) - 1
    if more:
        msg += f" (+{more} more error{'s' * (more > 1)})"
    return doc.error(full, msg, dotted(full_field))  # a profile's value names the profile's file


def _parse_input(doc: YamlDoc, path: tuple, value: str) -> InputRef:
    m = _STAGE_REF.match(value.strip())
    if m:
        sid, group = (m["id"][:-3], True) if m["id"].endswith("[*]") else (m["id"], False)  # [*]: the whole group
        if not re.match(STAGE_ID_PATTERN, sid):
            raise doc.error(path, f"bad stage reference {value!r}")
        return StageRef(sid, group)
    try:
        return parse_ref(value)
    except ValueError:
        raise doc.error(path, f"bad input {value!r}: expected ${{stage_id}}, name@alias or name@v3") from None


def _inputs(doc: YamlDoc, sid: str, kind: str, raw: dict, declared: dict[str, Input] | None) -> dict:
    out: dict[str, InputRef | list[InputRef]] = {}
    base = ("stages", sid, "inputs")
    for name, value in raw.items():
        if declared is not None and name not in declared:
            accepted = ", ".join(sorted(declared)) or "none"
            raise doc.error((*base, name), f"stage kind {kind!r} takes no input {name!r} (accepts: {accepted})")
        arity = declared[name].arity if declared else ""
        if isinstance(value, list):
            if arity in ("one", "optional") and len(value) != 1:
                raise doc.error((*base, name), f"input {name!r} takes one artifact, got a list of {len(value)}")
            if not value:
                raise doc.error((*base, name), f"input {name!r} is an empty list")
            refs = [_parse_input(doc, (*base, name, i), v) for i, v in enumerate(value)]
            twice = next((r for i, r in enumerate(refs) if r in refs[:i]), None)
            if twice is not None:
                raise doc.error((*base, name), f"input {name!r} names {twice} twice")
            out[name] = refs[0] if arity in ("one", "optional") else refs
        else:
            ref = _parse_input(doc, (*base, name), value)
            out[name] = [ref] if arity == "many" else ref
    for name, spec in (declared or {}).items():
        if spec.arity in ("one", "many") and name not in raw:
            raise doc.error(base if "inputs" in doc.data["stages"][sid] else ("stages", sid),
                            f"missing input {name!r} required by stage kind {kind!r}", f"stages.{sid}.inputs.{name}")
    return out


def _stage(doc: YamlDoc, spec: PipelineSpec, sid: str) -> Stage:
    s = spec.stages[sid]
    if not re.match(STAGE_ID_PATTERN, sid):
        raise doc.error(("stages", sid), f"bad stage id {sid!r}: use letters, digits and '_'", f"stages.{sid}")
    if s.kind not in STAGE_KINDS:
        raise doc.error(("stages", sid, "kind"),
                        f"unknown stage kind {s.kind!r}; known: {', '.join(sorted(STAGE_KINDS))}")
    try:
        cls = config_class(s.kind)
    except (ImportError, AttributeError) as e:
        raise doc.error(("stages", sid, "kind"), f"stage kind {s.kind!r} cannot be loaded: {e}") from None
    defaults = spec.defaults.get(s.kind, {})
    if spec.robot and takes_env(cls):  # the pipeline's robot, under what the kind's defaults and the stage set
        defaults = _merge({"env": {"robot": spec.robot}}, defaults)
    try:
        # relative paths in a config (an imported checkpoint) are read from the pipeline file's directory
        base_dir = Path(doc.file).parent if Path(doc.file).is_file() else Path.cwd()
        config = cls.model_validate(_merge(defaults, s.config, getattr(cls, "REPLACED", ())),
                                    context={"base_dir": base_dir})
    except ValidationError as err:
        first = err.errors()[0]["loc"]
        if first and first[0] not in s.config and first[0] in defaults:
            raise _validation_error(doc, err, ("defaults", s.kind), defaults) from None
        raise _validation_error(doc, err, ("stages", sid, "config"), s.config) from None
    except (TypeError, KeyError) as e:  # a validator that raised something other than ValueError
        raise doc.error(("stages", sid, "config"), f"{type(e).__name__}: {e}") from None
    _check_terrains(doc, sid, s.kind, config, s.config, defaults)
    inputs = _inputs(doc, sid, s.kind, s.inputs, declared_inputs(cls))
    where = {name: f"{doc.file}:{doc.line(('stages', sid, 'inputs', name))}" for name in inputs}
    return Stage(id=sid, kind=s.kind, config=config, inputs=inputs, artifact_name=s.name or spec.name_prefix + sid,
                 threads=s.threads, raw_config=dict(s.config), where=where)


def _check_terrains(doc: YamlDoc, sid: str, kind: str, config, raw: dict, defaults: dict) -> None:
    """Unknown terrain names and a mix no episode can be drawn from fail here, at load time, not when the content key
    asks for their fingerprints or the env divides by the weights."""
    where = ("stages", sid, "config", "terrains") if "terrains" in raw or "terrains" not in defaults \
        else ("defaults", kind, "terrains")
    for name in terrain_names(config):
        try:
            terrain_fingerprint(name)
        except ValueError as e:  # the catalogue's UnknownTerrainError / TerrainSpecError
            raise doc.error(where, str(e)) from None
    mix = getattr(config, "terrains", None)
    if isinstance(mix, dict):
        for name, weight in mix.items():
            if not math.isfinite(weight) or weight < 0:
                raise doc.error((*where, name), f"terrain weight {weight!r}: weights are finite and >= 0")
        if mix and sum(mix.values()) <= 0:
            raise doc.error(where, "every terrain weight is 0: nothing to sample episodes from")
    if mix is not None and not terrain_names(config):
        raise doc.error(where, "no terrains")


def _find_cycle(stages: dict[str, Stage], remaining: set[str]) -> list[str]:
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        if n in path:
            return path[path.index(n):] + [n]
        path.append(n)
        for u in stages[n].upstream():
            if u in remaining and (c := visit(u)):
                return c
        path.pop()
        return None

    for n in sorted(remaining):
        if c := visit(n):
            return list(reversed(c))
    return sorted(remaining)


def _order(doc: YamlDoc, stages: dict[str, Stage]) -> list[str]:
    for sid, st in stages.items():
        for name, value in st.inputs.items():
            for i, ref in enumerate(value if isinstance(value, list) else [value]):
                if isinstance(ref, StageRef) and ref.stage not in stages:
                    path = ("stages", sid, "inputs", name, i) if isinstance(value, list) else ("stages", sid,
                                                                                               "inputs", name)
                    if path not in doc.lines:
                        path = ("stages", sid, "inputs", name)
                    raise doc.error(path, f"unknown stage {ref.stage!r} in {ref}")
                if isinstance(ref, StageRef):
                    producer = stages[ref.stage]
                    made = producer.config.output_kind()
                    wrong = made and input_kind_error(st.kind, name, f"the output of stage {ref.stage!r}", made)
                    if wrong:
                        raise doc.error(("stages", sid, "inputs", name), wrong)
    order, done = [], set()
    while len(order) < len(stages):
        ready = [s for s in stages if s not in done and all(u in done for u in stages[s].upstream())]
        if not ready:
            cycle = _find_cycle(stages, set(stages) - done)
            raise doc.error(("stages", cycle[0]), f"dependency cycle: {' -> '.join(cycle)}", f"stages.{cycle[0]}")
        order.append(ready[0])
        done.add(ready[0])
    return order


def build_pipeline(doc: YamlDoc, default_name: str, seeds: dict[str, list[int]] | None = None) -> Pipeline:
    if not isinstance(doc.data, dict):
        raise doc.error((), "a pipeline file is a mapping with a `stages:` section", "")
    doc = apply_includes(doc)  # `include:` profiles' defaults under the file's own (orchestrator/profiles.py)
    try:
        spec = PipelineSpec.model_validate(doc.data)
    except ValidationError as err:
        raise _validation_error(doc, err, (), doc.data) from None
    load_plugins()
    for kind in spec.defaults:
        if kind not in STAGE_KINDS:
            raise doc.error(("defaults", kind), f"unknown stage kind {kind!r}; known: {', '.join(sorted(STAGE_KINDS))}")
    stages = {sid: _stage(doc, spec, sid) for sid in spec.stages}
    if spec.report.compare is not None:
        for method, starts in spec.report.compare.methods.items():
            for start, sid in starts.items():
                if sid not in stages:
                    raise doc.error(("report", "compare", "methods", method, start), f"no stage {sid!r} in stages",
                                    f"report.compare.methods.{method}.{start}")
    # seeds and sweeps: one stage per (sweep point, seed), after the file's own stages are checked
    stages, order, groups = expand(doc, spec, stages, _order(doc, stages), _stage, seeds)
    check_comparisons(doc, spec, stages, groups)
    names: dict[str, str] = {}
    for sid, st in stages.items():
        if st.artifact_name in names:
            raise doc.error(("stages", sid), f"registered name {st.artifact_name!r} also used by stage "
                            f"{names[st.artifact_name]!r}", f"stages.{sid}")
        names[st.artifact_name] = sid
    return Pipeline(name=spec.name or default_name, file=doc.file, stages=stages, order=order,
                    executor=spec.executor, spec=spec, groups=groups)


def load_pipeline(path: str | Path, seeds: dict[str, list[int]] | None = None) -> Pipeline:
    """`seeds`: YAML stage -> the seeds it runs with instead of the file's (`pipeline run --until-settled`)."""
    path = Path(path)
    return build_pipeline(load_yaml(path), re.sub(r"[^A-Za-z0-9_.\-]", "_", path.stem), seeds)


def parse_pipeline(text: str, file: str = "<pipeline>", name: str = "pipeline") -> Pipeline:
    return build_pipeline(parse_yaml(text, file), name)
