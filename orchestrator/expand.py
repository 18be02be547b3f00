"""Seeds and sweeps: a YAML stage with `replicates: N` / `seeds: [...]` and `sweep: {field: [values]}` becomes one
stage per (sweep point, seed), each its own content key, cache entry and registered artifact.

    expert_walk: {kind: expert, replicates: 3}             # expert_walk-s0, -s1, -s2: one group
    finetune:
      kind: finetune
      sweep: {learning_rate: [1.0e-4, 3.0e-5]}             # finetune-learning_rate_1e-4-s0, ...
      inputs: {start: "${distill}"}                        # seed k from distill's seed k (one-to-one)
    evaluate: {kind: evaluate, inputs: {policies: ["${finetune[*]}"]}}   # every seed and point, one stage

`${stage}` pairs seed by seed (seed k from seed k; a stage of one seed feeds every seed) and carries the upstream
sweep points down; `${stage[*]}` takes the whole group as a list. A stage that declares no seeds takes those of the
stages it pairs with, else the pipeline's `replicates:` / `seeds:` (not a stage that gathers a group, nor a LIGHT
one: an import has nothing to seed). Seed 0 is the config's default, so the first seed of a stage that had none keeps
its content key and its artifact. Names join the parts with '-' and write a decimal point as 'p' (0p5): MLflow
takes no '.' in a model name.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass, replace
from typing import Any, Callable

from pydantic import BaseModel

from orchestrator.errors import PipelineError
from orchestrator.schema import PipelineSpec, Stage, StageRef
from orchestrator.yamlsrc import YamlDoc

Axis = tuple[str, str]  # (the YAML stage that sweeps it, the config field's dotted path)
MAX_MEMBERS = 1000  # stages one YAML stage may become: a typo'd grid fails at load instead of filling memory


@dataclass
class Shape:
    """How one YAML stage expanded: its sweep axes (own and carried down), points, seeds and member ids."""

    axes: list[Axis]
    points: list[dict[Axis, Any]]
    seeds: list[int] | None  # None: not replicated
    members: dict[tuple[tuple, int], str]  # (point values, seed index) -> stage id

    def member(self, point: dict[Axis, Any], k: int) -> str:
        return self.members[(tuple(point[a] for a in self.axes), k)]

    @property
    def size(self) -> int:
        return len(self.seeds) if self.seeds else 1


def value_text(v: Any, i: int) -> str:
    """A sweep value as a name part: 1e-4, 0p5, true, walk; the value's index for a list or mapping."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):  # the shorter of 0.5 and 1e-4 spellings
        mant, _, exp = f"{v:e}".partition("e")
        sci = f"{mant.rstrip('0').rstrip('.')}e{int(exp)}"
        v = re.sub(r"e([+-])0*(\d)", lambda m: f"e{m[1].replace('+', '')}{m[2]}", f"{v:g}")
        v = sci if len(sci) < len(v) and float(sci) == float(v) else v
    if isinstance(v, (int, str)):
        return re.sub(r"[^A-Za-z0-9_\-]", "_", str(v).replace(".", "p")) or str(i)
    return str(i)


def set_path(config: dict, path: str, value: Any) -> dict:
    out = copy.deepcopy(config)
    cur = out
    *head, last = path.split(".")
    for p in head:
        cur = cur.setdefault(p, {}) if isinstance(cur.get(p, {}), dict) else cur
    cur[last] = value
    return out


def _field_error(cls: type[BaseModel], path: str) -> str:
    """'' when `path` names a field of the config model (into nested models; any key of a mapping field)."""
    model: Any = cls
    for i, part in enumerate(path.split(".")):
        fields = getattr(model, "model_fields", None)
        if fields is None:  # a mapping (env overrides, ...) takes any key
            return ""
        if part not in fields:
            where = ".".join(path.split(".")[:i]) or cls.__name__
            return f"{where} has no field {part!r} (fields: {', '.join(sorted(fields))})"
        ann = fields[part].annotation
        model = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else dict
    return ""


def _own_axes(doc: YamlDoc, sid: str, spec: PipelineSpec, cls: type[BaseModel]) -> list[tuple[Axis, list]]:
    out = []
    for path, values in spec.stages[sid].sweep.items():
        where = ("stages", sid, "sweep", path)
        if path == "seed":
            raise doc.error(where, "sweep over seed: use `replicates: N` or `seeds: [...]`")
        problem = _field_error(cls, path)
        if problem:
            raise doc.error(where, f"sweep over a field the {spec.stages[sid].kind} config lacks: {problem}")
        if not values:
            raise doc.error(where, "a sweep needs at least one value")
        out.append(((sid, path), list(values)))
    return out


def _declared(doc: YamlDoc, spec: PipelineSpec, sid: str, override: dict[str, list[int]]) -> tuple[list | None, bool]:
    """(seeds, explicit): the stage's own `seeds` / `replicates` (or an --until-settled override)."""
    s = spec.stages[sid]
    if sid in override:
        return list(override[sid]), True
    if s.seeds is not None and s.replicates is not None:
        raise doc.error(("stages", sid, "seeds"), "set `replicates` or `seeds`, not both")
    if (s.replicates or 0) > MAX_MEMBERS:
        raise doc.error(("stages", sid, "replicates"), f"replicates: {s.replicates}: at most {MAX_MEMBERS}")
    seeds = s.seeds if s.seeds is not None else (list(range(s.replicates)) if s.replicates else None)
    if seeds is not None and len(set(seeds)) != len(seeds):
        raise doc.error(("stages", sid, "seeds"), f"a seed listed twice: {seeds}")
    if seeds is not None and "seed" in s.config:
        raise doc.error(("stages", sid, "config", "seed"), "seed is set by `replicates` / `seeds`")
    return (None if seeds == [0] and s.replicates == 1 else seeds), seeds is not None


def _seeds(doc: YamlDoc, spec: PipelineSpec, st: Stage, shapes: dict[str, Shape], override: dict[str, list[int]]
           ) -> list[int] | None:
    sid = st.id
    seeds, explicit = _declared(doc, spec, sid, override)
    paired = [(name, r) for name, v in st.inputs.items() for r in (v if isinstance(v, list) else [v])
              if isinstance(r, StageRef) and not r.group and shapes[r.stage].seeds is not None]
    gathers = any(isinstance(r, StageRef) and r.group for r in st.input_refs())
    if not explicit and paired:
        seeds = list(shapes[paired[0][1].stage].seeds)
    elif not explicit and not gathers and not st.config.LIGHT and (spec.seeds or spec.replicates):
        seeds = list(spec.seeds or range(spec.replicates))
        if seeds == [0]:
            seeds = None
    size = len(seeds) if seeds else 1
    for name, r in paired:
        if shapes[r.stage].size != size:
            raise doc.error(("stages", sid, "inputs", name), f"fan-out between groups of different sizes: stage "
                            f"{sid!r} has {size} seed(s), {r} has {shapes[r.stage].size}; write "
                            f"${{{r.stage}[*]}} to take them all, or give {sid!r} as many seeds")
    return seeds


def _rewire(doc: YamlDoc, st: Stage, shapes: dict[str, Shape], point: dict[Axis, Any], k: int
            ) -> tuple[dict, tuple[str, ...]]:
    """(inputs, the members read through a `[*]`) of one member."""
    gathered: list[str] = []

    def one(r) -> list:
        if not isinstance(r, StageRef):
            return [r]
        sh = shapes[r.stage]
        if r.group:
            gathered.extend(sh.members.values())
            return [StageRef(m) for m in sh.members.values()]
        return [StageRef(sh.member(point, k if sh.size > 1 else 0))]

    out = {}
    for name, v in st.inputs.items():
        refs = [x for r in (v if isinstance(v, list) else [v]) for x in one(r)]
        if not isinstance(v, list) and len(refs) != 1:
            raise doc.error(("stages", st.id, "inputs", name), f"input {name!r} takes one artifact; {v} is "
                            f"{len(refs)} (put it in a list where the stage kind takes many)")
        out[name] = refs if isinstance(v, list) else refs[0]
    return out, tuple(dict.fromkeys(gathered))


def _labels(axes: list[Axis]) -> list[str]:
    """Name parts of the axes: the field's last part, its whole path where two would read the same."""
    leaf = [p.split(".")[-1] for _, p in axes]
    return [lf if leaf.count(lf) == 1 else p.replace(".", "_") for lf, (_, p) in zip(leaf, axes)]


Build = Callable[[YamlDoc, PipelineSpec, str], Stage]


def _member(doc: YamlDoc, spec: PipelineSpec, st: Stage, build: Build, overrides: dict[str, Any], what: str) -> Stage:
    """The stage validated with its seed and its own sweep values set (an error names the sweep or seeds line)."""
    if not overrides:
        return st
    s = spec.stages[st.id]
    raw = s.config
    for path, value in overrides.items():
        raw = set_path(raw, path, value)
    sp = spec.model_copy(update={"stages": {**spec.stages, st.id: s.model_copy(update={"config": raw})}})
    try:
        return build(doc, sp, st.id)
    except PipelineError as e:
        key = "sweep" if s.sweep else ("seeds" if s.seeds is not None else "replicates")
        line = doc.line(("stages", st.id, key))
        raise PipelineError(f"{what}: {e.message}", doc.file, line, f"stages.{st.id}.{key}") from None


def expand_stage(doc: YamlDoc, spec: PipelineSpec, st: Stage, shapes: dict[str, Shape], build: Build,
                 override: dict[str, list[int]]) -> list[Stage]:
    """The stages one YAML stage becomes (itself, rewired, when it has neither seeds nor sweep points)."""
    sid = st.id
    own = _own_axes(doc, sid, spec, type(st.config))
    inherited: list[tuple[Axis, list]] = []
    for r in st.input_refs():
        if isinstance(r, StageRef) and not r.group:
            sh = shapes[r.stage]
            for a in sh.axes:
                if a not in dict(inherited):
                    inherited.append((a, list(dict.fromkeys(p[a] for p in sh.points))))
    axes = inherited + own
    seeds = _seeds(doc, spec, st, shapes, override)
    size = len(seeds or [None]) * math.prod(len(v) for _, v in axes)
    if size > MAX_MEMBERS:
        raise doc.error(("stages", sid, "sweep" if own else "inputs"), f"stage {sid!r} would become {size} stages "
                        f"(sweep points × seeds); at most {MAX_MEMBERS}")
    labels = _labels([a for a, _ in axes])
    out, members = [], {}
    for values in itertools.product(*(v for _, v in axes)):
        point = dict(zip((a for a, _ in axes), values))
        suffix = "".join(f"-{lb}_{value_text(v, vals.index(v))}" for lb, v, (_, vals) in zip(labels, values, axes))
        for k, seed in enumerate(seeds or [None]):
            overrides = {p: v for (origin, p), v in point.items() if origin == sid}
            if seed is not None:
                overrides["seed"] = seed
            mid = sid + suffix + (f"-s{seed}" if seed is not None else "")
            built = _member(doc, spec, st, build, overrides, mid)
            inputs, gathered = _rewire(doc, st, shapes, point, k)
            member = replace(built, id=mid, artifact_name=st.artifact_name + mid[len(sid):],
                             inputs=inputs, gathered=gathered, base=sid, raw_config=st.raw_config,
                             group=(st.artifact_name + suffix) if seed is not None else "", seed=seed,
                             point={p: v for (_, p), v in point.items()}, group_seeds=tuple(seeds or ()))
            members[(tuple(values), k)] = mid
            out.append(member)
    shapes[sid] = Shape([a for a, _ in axes], [dict(zip((a for a, _ in axes), v))
                                               for v in itertools.product(*(v for _, v in axes))], seeds, members)
    return out


def expand(doc: YamlDoc, spec: PipelineSpec, stages: dict[str, Stage], order: list[str], build: Build,
           override: dict[str, list[int]] | None = None) -> tuple[dict[str, Stage], list[str], dict[str, list[str]]]:
    """(stages, topological order, groups: YAML stage or sweep point id -> its stage ids) after expansion."""
    if spec.seeds is not None and spec.replicates is not None:
        raise doc.error(("seeds",), "set `replicates` or `seeds`, not both")
    if (spec.replicates or 0) > MAX_MEMBERS or len(set(spec.seeds or ())) != len(spec.seeds or ()):
        raise doc.error(("replicates",) if spec.replicates else ("seeds",),
                        f"at most {MAX_MEMBERS} seeds, each once (got {spec.replicates or spec.seeds})")
    shapes: dict[str, Shape] = {}
    out: dict[str, Stage] = {}
    groups: dict[str, list[str]] = {}
    for sid in order:
        members = expand_stage(doc, spec, stages[sid], shapes, build, override or {})
        for m in members:
            if m.id in out or (m.id != sid and m.id in stages):
                raise doc.error(("stages", sid), f"expanded stage id {m.id!r} is also a stage of the file")
            out[m.id] = m
        groups[sid] = [m.id for m in members]
        for m in members:
            point_id = m.id if m.seed is None else m.id.rsplit("-s", 1)[0]
            if point_id != sid:
                groups.setdefault(point_id, []).append(m.id)
    return out, list(out), groups


def fan_in(pipeline) -> dict[str, str]:
    """Expanded stage -> the stages it reads ('expert_walk-s1'; '${x[*]}' shown as 'x[*] (3)'), for `pipeline plan`;
    empty for a pipeline without seeds or sweeps."""
    if all(len(v) == 1 and v[0] == k for k, v in pipeline.groups.items()):
        return {}
    out = {}
    for sid in pipeline.order:
        st = pipeline.stages[sid]
        ups = st.upstream()
        parts, seen = [], set()
        for u in ups:
            base = pipeline.stages[u].base or u
            members = pipeline.groups.get(base, [u])
            if len(members) > 1 and set(members) <= set(ups):
                if base not in seen:
                    parts.append(f"{base}[*] ({len(members)})")
                    seen.add(base)
            elif base not in seen or u not in members:
                parts.append(u)
        if parts:
            out[sid] = ", ".join(parts)
    return out


def without(st: Stage, lost: set[str]) -> Stage | str:
    """`st` reading its groups without the members in `lost` (failed seeds), or why it cannot: an input left empty."""
    inputs = {}
    for name, v in st.inputs.items():
        keep = [r for r in (v if isinstance(v, list) else [v]) if not (isinstance(r, StageRef) and r.stage in lost)]
        if not keep:
            return f"every stage of its input {name!r} failed ({', '.join(sorted(lost))})"
        inputs[name] = keep if isinstance(v, list) else keep[0]
    return replace(st, inputs=inputs)


def group_metadata(st: Stage) -> dict[str, Any]:
    """What the registry records of a group member (metadata and MLflow tags): {} for a stage of no group."""
    if not st.group:
        return {}
    return {"group": st.group, "seed": st.seed, "group_seeds": list(st.group_seeds), "point": dict(st.point),
            "stage": st.base}


def grown(pipeline_groups: dict[str, list[str]], stages: dict[str, Stage], arms: list[str], n: int
          ) -> dict[str, list[int]]:
    """Seed overrides giving `arms` (and the replicated YAML stages they pair with upstream) `n` seeds: the seeds
    they have, then the next unused ones."""
    todo = [m for arm in arms for m in pipeline_groups.get(arm, [arm])]
    arm_bases = {stages[m].base or m for m in todo}
    bases: set[str] = set()
    while todo:
        st = stages[todo.pop()]
        base = st.base or st.id
        if base in bases or (st.seed is None and base not in arm_bases):  # unreplicated upstream: feeds every seed
            continue
        bases.add(base)
        todo += [r.stage for r in st.input_refs() if isinstance(r, StageRef)]
    out = {}
    for base in bases:
        have = [stages[m].seed for m in pipeline_groups[base] if stages[m].seed is not None] or [0]
        have = list(dict.fromkeys(have))
        nxt = max(have) + 1
        while len(have) < n:
            have.append(nxt)
            nxt += 1
        out[base] = have
    return out
