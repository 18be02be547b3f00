"""The concrete StageContext a worker gives a running stage.

Workers never touch MLflow: metrics go to `metrics.jsonl` and params to `params.json` in the work directory, progress
to `progress.json` (rewritten atomically, polled by the driver for its progress bars); the driver mirrors all of it
into the stage's MLflow run when the stage ends.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

from stages.base import InputArtifact

METRICS_FILE, PARAMS_FILE, PROGRESS_FILE = "metrics.jsonl", "params.json", "progress.json"
CHECKPOINT_FILE = "checkpoint.pt"


def write_json_atomic(path: Path, data: Any) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, default=str))
    os.replace(tmp, path)


class WorkerContext:
    def __init__(self, workdir: Path, inputs: dict[str, InputArtifact | list[InputArtifact]], num_threads: int,
                 stage_id: str = ""):
        self.workdir = Path(workdir)
        self.output_dir = self.workdir / "output"
        self.inputs = inputs
        self.num_threads = num_threads
        self.stage_id = stage_id
        self._last_progress = 0.0
        self._params: dict[str, Any] = {}
        self.output_dir.mkdir(parents=True, exist_ok=True)

    def checkpoint_path(self) -> Path:
        return self.workdir / CHECKPOINT_FILE

    def log_metrics(self, metrics: dict[str, float], step: int) -> None:
        clean = {k: float(v) for k, v in metrics.items() if v is not None and math.isfinite(float(v))}
        line = json.dumps({"step": int(step), "t": int(time.time() * 1000), "metrics": clean})
        with (self.workdir / METRICS_FILE).open("a") as f:
            f.write(line + "\n")

    def log_params(self, params: dict[str, Any]) -> None:
        path = self.workdir / PARAMS_FILE
        if not self._params and path.exists():
            self._params = json.loads(path.read_text())
        self._params.update(params)
        write_json_atomic(path, self._params)

    def progress(self, step: int, total: int, **fields: float) -> None:
        now = time.monotonic()
        if now - self._last_progress < 0.2 and step < total:  # the driver polls twice a second
            return
        self._last_progress = now
        write_json_atomic(self.workdir / PROGRESS_FILE, {"step": int(step), "total": int(total),
                                                         "fields": {k: float(v) for k, v in fields.items()}})


def read_progress(workdir: Path) -> dict[str, Any] | None:
    try:
        return json.loads((Path(workdir) / PROGRESS_FILE).read_text())
    except (OSError, ValueError):
        return None


def read_curves(workdir: Path) -> list[tuple[str, float, int, int]]:
    """(key, value, step, timestamp) from metrics.jsonl; a resumed stage re-logs steps after its checkpoint, so the
    last value per (key, step) wins."""
    path = Path(workdir) / METRICS_FILE
    if not path.exists():
        return []
    latest: dict[tuple[str, int], tuple[float, int]] = {}
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except ValueError:  # a line cut short by a kill
            continue
        for k, v in row.get("metrics", {}).items():
            latest[(k, int(row["step"]))] = (float(v), int(row.get("t", 0)))
    return [(k, v, step, t) for (k, step), (v, t) in sorted(latest.items(), key=lambda kv: (kv[0][1], kv[0][0]))]


def read_params(workdir: Path) -> dict[str, Any]:
    try:
        return json.loads((Path(workdir) / PARAMS_FILE).read_text())
    except (OSError, ValueError):
        return {}
