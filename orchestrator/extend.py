"""`parkour add-terrain … --pipeline FILE`: append one repeated fine-tuning stage on a new terrain (and its evaluation)
after the pipeline's last fine-tune — the paper's *climb down on stones* experiment as one YAML entry.

The new entries are inserted as text at the end of the `stages:` block, so the file's comments and layout survive.
By default the result goes to a new file next to the original (`<stem>_<terrain>.yaml`): the original keeps working,
and because the shared stages have the same content keys, running the new file reuses every artifact and trains only
the two new stages. `--in-place` edits the file instead. The result is validated before anything is written, and
written atomically.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import yaml

from orchestrator.errors import PipelineError
from orchestrator.loader import load_pipeline
from orchestrator.schema import Pipeline
from orchestrator.yamlsrc import load_yaml

FINETUNE, EVALUATE = "finetune", "evaluate"


def mix_terrains(old: dict[str, float], new: str, fraction: float) -> dict[str, float]:
    """Old mix scaled to 1 - fraction, the new terrain at `fraction` (1.0: the new terrain alone)."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"--mix must be in (0, 1], got {fraction}")
    old = {k: float(v) for k, v in old.items() if k != new}
    total = sum(old.values())
    if fraction == 1.0 or total <= 0:
        return {new: 1.0}
    mixed = {k: round(v / total * (1.0 - fraction), 6) for k, v in old.items()}
    mixed[new] = round(fraction, 6)
    return mixed


def _terrain_weights(value: Any) -> dict[str, float]:
    if isinstance(value, dict):
        return {str(k): float(v) for k, v in value.items()}
    if isinstance(value, str):
        return {value: 1.0}
    items = list(value or [])
    return {str(t): 1.0 / len(items) for t in items}


def _unique(pipeline: Pipeline, base: str) -> str:
    sid, n = base, 2
    while sid in pipeline.stages:
        sid, n = f"{base}_{n}", n + 1
    return sid


def new_entries(pipeline: Pipeline, terrain: str, fraction: float) -> dict[str, dict[str, Any]]:
    """The stage entries (as YAML data) that extend `pipeline` with a fine-tune on `terrain`."""
    finetunes = [s for s in pipeline.order if pipeline.stages[s].kind == FINETUNE]
    if not finetunes:
        raise PipelineError(f"no {FINETUNE!r} stage to continue from", pipeline.file)
    last = pipeline.stages[finetunes[-1]]  # last in topological order: no fine-tune descends from it
    terrains = getattr(last.config, "terrains", None)
    if terrains is None:
        raise PipelineError(f"stage {last.id!r} has no `terrains` field to extend", pipeline.file)
    mixed = mix_terrains(_terrain_weights(terrains), terrain, fraction)
    ft_id = _unique(pipeline, f"{FINETUNE}_{terrain}")
    base = last.base or last.id  # a replicated or swept fine-tune: the new one pairs with each of its seeds and points
    grouped = len(pipeline.groups.get(base, [base])) > 1
    ft: dict[str, Any] = {"kind": FINETUNE, "inputs": {"start": "${" + base + "}"},
                          "config": {**last.raw_config, "terrains": mixed}}
    if last.threads:
        ft["threads"] = last.threads
    evals = [s for s in pipeline.order if pipeline.stages[s].kind == EVALUATE]
    if evals:
        ev_last = pipeline.stages[evals[-1]]
        old = list(_terrain_weights(getattr(ev_last.config, "terrains", None) or []))
        ev_config = {**ev_last.raw_config, "terrains": [*old, *([] if terrain in old else [terrain])]}
    else:
        ev_config = {"terrains": sorted(mixed)}
    ev_id = _unique(pipeline, f"{EVALUATE}_{terrain}")
    whole = "[*]" if grouped else ""
    ev = {"kind": EVALUATE, "inputs": {"policies": ["${" + base + whole + "}", "${" + ft_id + whole + "}"]},
          "config": ev_config}
    return {ft_id: ft, ev_id: ev}


def _insert(text: str, file: str, entries: dict[str, Any], comment: str) -> str:
    doc = load_yaml(Path(file)) if Path(file).exists() else None
    node = doc.node if doc else None
    stages = next((v for k, v in node.value if k.value == "stages"), None) if node else None
    if stages is None or getattr(stages, "flow_style", False) or not stages.value:
        data = yaml.safe_load(text)  # flow-style stages: re-emit the whole file (comments are lost)
        data["stages"].update(entries)
        return f"# {comment}\n" + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)
    indent = stages.value[0][0].start_mark.column
    end = stages.value[-1][1].end_mark
    at = end.line if end.column == 0 else end.line + 1
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    body = yaml.safe_dump(entries, sort_keys=False, default_flow_style=None, width=110)
    block = ["\n", " " * indent + f"# {comment}\n"] + [(" " * indent + ln if ln.strip() else ln) + "\n"
                                                  for ln in body.splitlines()]
    return "".join(lines[:at] + block + (["\n"] if lines[at:] else []) + lines[at:])


def _path_nodes(node) -> list:
    """The scalars of a pipeline document that hold paths relative to its file: `include` and each `import`
    stage's `config.path`."""
    def get(mapping, key):
        return next((v for k, v in mapping.value if getattr(k, "value", None) == key), None) \
            if isinstance(mapping, yaml.MappingNode) else None

    out = []
    include = get(node, "include")
    out += include.value if isinstance(include, yaml.SequenceNode) else [include] if include is not None else []
    stages = get(node, "stages")
    for _, stage in stages.value if isinstance(stages, yaml.MappingNode) else []:
        kind = get(stage, "kind")
        if kind is not None and kind.value == "import":
            out.append(get(get(stage, "config"), "path"))
    return [n for n in out if isinstance(n, yaml.ScalarNode)]


def rebase_paths(text: str, source_dir: Path, target_dir: Path) -> str:
    """`text` with its relative paths (`_path_nodes`) rewritten to hold from `target_dir` instead of
    `source_dir`, so a pipeline written elsewhere (`--out`) still finds its checkpoints and profiles."""
    if source_dir.resolve() == target_dir.resolve():
        return text
    spans = []
    for n in _path_nodes(yaml.compose(text)):
        if not Path(n.value).expanduser().is_absolute():
            new = os.path.relpath((source_dir / n.value).resolve(), target_dir.resolve())
            spans.append((n.start_mark.index, n.end_mark.index, json.dumps(new)))
    for start, end, new in sorted(spans, reverse=True):
        text = text[:start] + new + text[end:]
    return text


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def extend_pipeline(path: Path, terrain: str, fraction: float, out: Path | None = None,
                    in_place: bool = False) -> tuple[Path, list[str]]:
    """Write the extended pipeline; returns (file written, new stage ids)."""
    path = Path(path)
    pipeline = load_pipeline(path)
    entries = new_entries(pipeline, terrain, fraction)
    target = path if in_place else Path(out) if out else path.with_name(f"{path.stem}_{terrain}.yaml")
    if target.is_dir() or not target.parent.is_dir():
        raise PipelineError(f"--out {target}: {'a directory' if target.is_dir() else 'no such directory'}; name a "
                            "file in an existing directory", str(target))
    text = _insert(path.read_text(), str(path), entries,
                   f"repeated fine-tuning on {terrain} (parkour add-terrain {terrain} --mix {fraction:g})")
    text = rebase_paths(text, path.parent, target.parent)
    if target.exists() and target != path and not in_place and out is None and target.read_text() != text:
        raise PipelineError(f"{target} exists; pass --out FILE or --in-place", str(target))
    # validated where it will live (relative paths resolve from there), then moved into place: nothing half-written
    tmp = target.with_name(f".{target.stem}.{os.getpid()}.tmp{target.suffix}")
    try:
        tmp.write_text(text)
        load_pipeline(tmp)
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
    return target, list(entries)
