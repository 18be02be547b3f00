"""Replicate groups as the statistics see them (stages/evaluate/stats.py): which seeds a group declared, which have an
artifact, and each one's roll-outs per terrain in an evaluation's matrix. A pipeline's named `comparisons:` are
checked at load time here; `parkour compare A B` reads groups from the registry's `group` tags.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from orchestrator.schema import Pipeline, PipelineSpec, Stage, StageRef
from orchestrator.yamlsrc import YamlDoc


def check_comparisons(doc: YamlDoc, spec: PipelineSpec, stages: dict[str, Stage], groups: dict[str, list[str]]
                      ) -> None:
    """Each comparison names two groups (a stage, or one sweep point of a swept one) and an evaluation that takes
    every stage of both."""
    for name, c in spec.comparisons.items():
        where = ("comparisons", name)
        if c.evaluation not in groups:
            raise doc.error((*where, "evaluation"), f"comparison {name!r}: no stage {c.evaluation!r}")
        evaluated = {r.stage for m in groups[c.evaluation] for r in stages[m].input_refs() if isinstance(r, StageRef)}
        for arm in ("a", "b"):
            sid = getattr(c, arm)
            if sid not in groups:
                raise doc.error((*where, arm), f"comparison {name!r}: no stage {sid!r}")
            points = [p for p in groups if p != sid and stages[groups[p][0]].base == sid]
            if len({json.dumps(stages[m].point, sort_keys=True, default=str) for m in groups[sid]}) > 1:
                raise doc.error((*where, arm), f"comparison {name!r}: stage {sid!r} is swept; name one point: "
                                f"{', '.join(sorted(points))}")
            if not set(groups[sid]) <= evaluated:
                raise doc.error((*where, "evaluation"), f"comparison {name!r}: stage {c.evaluation!r} does not "
                                f"evaluate every seed of {sid!r} (give it ${{{sid}[*]}})")
        terrains = getattr(stages[groups[c.evaluation][0]].config, "terrains", None)
        if c.terrain is not None and isinstance(terrains, list) and c.terrain not in terrains:
            raise doc.error((*where, "terrain"), f"comparison {name!r}: {c.evaluation!r} does not evaluate "
                            f"{c.terrain!r} (it evaluates {', '.join(terrains)})")


def evaluation_terrains(path: Path) -> list[str]:
    return list(dict.fromkeys(c["terrain"] for c in json.loads((path / "matrix.json").read_text())))


def _by_digest(registry, counts: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The same cells keyed by the evaluated artifacts' digests (a cached artifact has another name's ref too)."""
    from registry import RegistryError

    out = {}
    for ref, cells in counts.items():
        try:
            out[registry.resolve(ref).digest] = cells
        except (RegistryError, ValueError):  # a label that is no ref here: matched by ref only
            continue
    return out


def _current_or_newest(registry, row, name: str):
    from registry import RegistryError

    try:
        return registry.resolve(row.artifact if row.status == "cached" else name)
    except RegistryError:
        return None


def pipeline_groups(pipeline: Pipeline, registry, name: str):
    """(group a, group b, terrains) of the pipeline's comparison `name`, from the current artifacts of its stages
    (a seed without one, failed or not run, leaves its group incomplete) and the evaluation's current artifact, else
    its newest (one that ran without a failed seed: that seed shows as not evaluated)."""
    from orchestrator.plan import plan
    from stages.evaluate.stats import Group, matrix_counts

    c = pipeline.spec.comparisons[name]
    rows = {r.id: r for r in plan(pipeline, registry)}
    counts: dict[str, dict[str, Any]] = {}
    terrains: list[str] = []
    for m in pipeline.groups[c.evaluation]:
        rec = _current_or_newest(registry, rows[m], pipeline.stages[m].artifact_name)
        if rec is not None:
            counts.update(matrix_counts(Path(rec.path), rec.metadata.get("labels") or {}))
            terrains += [t for t in evaluation_terrains(Path(rec.path)) if t not in terrains]
    digests = _by_digest(registry, counts)

    def group(arm: str) -> Group:
        cells, expected, failed = {}, [], []
        for m in pipeline.groups[arm]:
            st, row = pipeline.stages[m], rows[m]
            seed = st.seed if st.seed is not None else 0
            expected.append(seed)
            if row.status != "cached":
                failed.append(seed)
            else:
                rec = registry.resolve(row.artifact)
                found = counts.get(rec.ref) or digests.get(rec.digest)
                if found is not None:
                    cells[seed] = found
        return Group(arm, cells, tuple(expected), tuple(failed))

    return group(c.a), group(c.b), [c.terrain] if c.terrain else terrains


def registry_group(registry, name: str) -> tuple[list, tuple[int, ...]]:
    """(records, declared seeds) of the group `name` (the `group` tag), newest version per member; an artifact name
    without a group is a group of one."""
    newest: dict[str, Any] = {}
    for rec in registry.list():
        if rec.metadata.get("group") == name and (rec.name not in newest or rec.version > newest[rec.name].version):
            newest[rec.name] = rec
    if not newest:
        rec = registry.resolve(name)
        return [rec], (int(rec.config.get("seed", 0) or 0),)
    members = sorted(newest.values(), key=lambda r: r.metadata.get("seed", 0))
    declared = max((tuple(r.metadata.get("group_seeds") or ()) for r in members), key=len)
    return members, declared or tuple(r.metadata.get("seed", 0) for r in members)


def newest_evaluation(registry, refs: set[str]):
    """The newest evaluation artifact that evaluated at least one of each set of refs given (a list of sets)."""
    for rec in sorted(registry.list(kind="evaluation"), key=lambda r: r.created, reverse=True):
        evaluated = set((rec.metadata.get("labels") or {}).values()) | set(rec.parents)
        if all(evaluated & s for s in refs):
            return rec
    return None


def registry_groups_of(registry, rec) -> list:
    """The replicate groups among an evaluation record's policies, as stats.Groups of its cells."""
    from registry import RegistryError

    names = []
    for ref in (rec.metadata.get("labels") or {}).values():
        try:
            group = registry.resolve(ref).metadata.get("group")
        except (RegistryError, ValueError):
            continue
        if group and group not in names:
            names.append(group)
    return [_group_in(registry, name, *registry_group(registry, name), rec) for name in names]


def _group_in(registry, name: str, members: list, declared: tuple[int, ...], rec):
    """The group `name` as its cells in the evaluation `rec`."""
    from stages.evaluate.stats import Group, matrix_counts

    counts = matrix_counts(Path(rec.path), rec.metadata.get("labels") or {})
    digests = _by_digest(registry, counts)
    cells = {}
    for r in members:
        found = counts.get(r.ref) or digests.get(r.digest)
        if found is not None:
            cells[int(r.metadata.get("seed", r.config.get("seed", 0)) or 0)] = found
    have = {int(r.metadata.get("seed", r.config.get("seed", 0)) or 0) for r in members}
    return Group(name, cells, declared, tuple(s for s in declared if s not in have))


def registry_groups(registry, a: str, b: str, evaluation: str | None = None):
    """(group a, group b, terrains, evaluation ref) for `parkour compare A B`."""
    arms = [registry_group(registry, a), registry_group(registry, b)]
    if evaluation:
        rec = registry.resolve(evaluation)
    else:
        rec = newest_evaluation(registry, [{r.ref for r in members} for members, _ in arms])
        if rec is None:
            raise LookupError(f"no evaluation holds both {a} and {b}; run one (an evaluate stage with "
                              f"${{stage[*]}} of each) or name it with --evaluation")
    ga, gb = (_group_in(registry, name, members, declared, rec) for name, (members, declared) in zip((a, b), arms))
    return ga, gb, evaluation_terrains(Path(rec.path)), rec.ref
