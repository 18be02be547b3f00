"""`parkour stage run KIND --config FILE.yaml`: one stage outside any pipeline, through the same engine (cache,
resume, registration) as a one-stage pipeline.

The config file is either the stage config itself, or `{config: {...}, inputs: {name: ref or [refs]}, name: ...}`.
"""

from __future__ import annotations

from pathlib import Path

from orchestrator.errors import PipelineError
from orchestrator.loader import build_pipeline
from orchestrator.schema import Pipeline
from orchestrator.yamlsrc import YamlDoc, load_yaml

_WRAPPED = {"config", "inputs", "name", "threads"}


def standalone_pipeline(kind: str, config_file: Path | None, inputs: list[str] = (), name: str | None = None
                        ) -> Pipeline:
    if config_file is not None:
        doc = load_yaml(Path(config_file))
        file, data = doc.file, doc.data if doc.data is not None else {}
    else:
        doc, file, data = YamlDoc("<no config>", "", {}), "<no config>", {}
    if not isinstance(data, dict):
        raise PipelineError("a stage config file is a mapping", file, 1)
    wrapped = "config" in data and set(data) <= _WRAPPED
    entry = dict(data) if wrapped else {"config": data}
    stage_inputs = dict(entry.get("inputs") or {})
    for item in inputs:
        key, sep, ref = item.partition("=")
        if not sep or not key or not ref:
            raise PipelineError(f"--input {item!r}: expected NAME=REF (e.g. start=distill@latest)")
        if key in stage_inputs:
            prev = stage_inputs[key]
            stage_inputs[key] = [*(prev if isinstance(prev, list) else [prev]), ref]
        else:
            stage_inputs[key] = ref
    entry["inputs"] = stage_inputs
    if name:
        entry["name"] = name
    sid = (entry.get("name") or kind).replace("-", "_").replace(".", "_")
    lines = {("stages", sid, *(p if wrapped else ("config", *p))): n for p, n in doc.lines.items() if p}
    synthetic = YamlDoc(file=file, text=doc.text, lines={(): 1, **lines},
                        data={"name": "standalone", "stages": {sid: {"kind": kind, **entry}}})
    try:
        return build_pipeline(synthetic, "standalone")
    except PipelineError as e:  # name fields as they appear in the stage's own file
        field = e.field.removeprefix(f"stages.{sid}.")
        if not wrapped:
            field = field.removeprefix("config.")
        raise PipelineError(e.message, e.file, e.line, field) from None
