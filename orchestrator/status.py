"""`pipeline status`: for each stage, done (with its artifact), running (someone holds its claim), failed (with the
error), resumable (a checkpoint is waiting), interrupted (stopped before any checkpoint), pending or blocked."""

from __future__ import annotations

import json
from typing import Any

from orchestrator.context import CHECKPOINT_FILE, read_progress
from orchestrator.plan import plan, workdir
from orchestrator.schema import Pipeline
from registry.locks import is_locked
from registry.store import Registry


def pipeline_status(pipeline: Pipeline, registry: Registry) -> list[dict[str, Any]]:
    rows = []
    for sp in plan(pipeline, registry):
        row: dict[str, Any] = {"id": sp.id, "kind": sp.kind, "status": "pending", "artifact": sp.artifact,
                               "key": sp.key, "progress": None, "error": "", "reason": sp.reason, "workdir": None}
        if sp.status == "cached":
            row["status"] = "done"
        elif sp.status == "blocked":
            row["status"] = "blocked"
        elif sp.key:
            wd = workdir(registry, sp.key)
            row["workdir"] = str(wd) if wd.exists() else None
            try:
                state = json.loads((wd / "state.json").read_text())
            except (OSError, ValueError):
                state = {}
            row["progress"] = read_progress(wd)
            if is_locked(registry.home / "locks" / f"{sp.key}.lock"):
                row["status"] = "running"
            elif state.get("state") == "failed":
                row["status"], row["error"] = "failed", state.get("error", "")
            elif (wd / CHECKPOINT_FILE).exists():
                row["status"] = "resumable"
            elif state.get("state") in ("interrupted", "running"):  # stopped before its first checkpoint
                row["status"] = "interrupted"
        rows.append(row)
    return rows
