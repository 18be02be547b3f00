"""Which stages are cached, which must run, which are blocked — decided from content keys without running anything.

A stage's key needs its inputs' digests, so a stage downstream of one that must run is `run` with its key unknown
until that input exists.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from orchestrator.keys import content_key
from orchestrator.schema import Pipeline, Stage, StageRef
from registry.record import ArtifactRecord
from registry.store import Registry, RegistryError
from stages.base import input_kind_error


class Blocked(Exception):
    pass


@dataclass
class StagePlan:
    id: str
    kind: str
    status: str  # cached | run | blocked
    key: str | None = None
    artifact: str | None = None
    reason: str = ""

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def resolve_inputs(stage: Stage, registry: Registry, upstream: dict[str, ArtifactRecord]
                   ) -> dict[str, ArtifactRecord | list[ArtifactRecord]]:
    """Input name → registry record(s); registry refs are looked up, `${id}` come from this run."""
    def one(name: str, ref) -> ArtifactRecord:
        if isinstance(ref, StageRef):
            return upstream[ref.stage]
        try:
            rec = registry.verified(registry.resolve(ref))
        except RegistryError as e:  # missing, or damaged (DamagedArtifact)
            raise Blocked(str(e)) from None
        wrong = input_kind_error(stage.kind, name, rec.ref, rec.kind)
        if wrong:
            raise Blocked(wrong)
        return rec

    return {name: [one(name, r) for r in v] if isinstance(v, list) else one(name, v)
            for name, v in stage.inputs.items()}


def stage_key(stage: Stage, inputs: dict[str, ArtifactRecord | list[ArtifactRecord]]) -> str:
    digests = {n: [r.digest for r in v] if isinstance(v, list) else v.digest for n, v in inputs.items()}
    return content_key(stage.kind, stage.config, digests)


def flat_records(inputs: dict[str, ArtifactRecord | list[ArtifactRecord]]) -> list[ArtifactRecord]:
    out: list[ArtifactRecord] = []
    for v in inputs.values():
        out.extend(v if isinstance(v, list) else [v])
    return out


def plan(pipeline: Pipeline, registry: Registry, force: set[str] | frozenset[str] = frozenset()) -> list[StagePlan]:
    unknown = set(force) - set(pipeline.stages)
    if unknown:
        raise KeyError(f"--force: no stage {', '.join(sorted(unknown))} in {pipeline.file}")
    out: dict[str, StagePlan] = {}
    cached: dict[str, ArtifactRecord] = {}
    for sid in pipeline.order:
        st = pipeline.stages[sid]
        ups = st.upstream()
        blocked = [u for u in ups if out[u].status == "blocked"]
        waiting = [u for u in ups if out[u].status == "run"]
        if blocked:
            out[sid] = StagePlan(sid, st.kind, "blocked", reason=f"needs blocked stage {blocked[0]}")
            continue
        if waiting:
            out[sid] = StagePlan(sid, st.kind, "run", reason=f"after {', '.join(waiting)}")
            continue
        try:
            key = stage_key(st, resolve_inputs(st, registry, cached))
        except Blocked as e:
            out[sid] = StagePlan(sid, st.kind, "blocked", reason=str(e))
            continue
        rec = None if sid in force else registry.find(key, name=st.artifact_name)
        problem = registry.damage(rec, pipeline_file=pipeline.file) if rec is not None else ""
        if problem:
            out[sid] = StagePlan(sid, st.kind, "blocked", key=key, artifact=rec.ref, reason=problem)
        elif rec is not None:
            cached[sid] = rec
            out[sid] = StagePlan(sid, st.kind, "cached", key=key, artifact=rec.ref)
        else:
            out[sid] = StagePlan(sid, st.kind, "run", key=key, reason="forced" if sid in force else "not cached")
    return [out[s] for s in pipeline.order]


def workdir(registry: Registry, key: str) -> Path:
    return registry.home / "work" / key
