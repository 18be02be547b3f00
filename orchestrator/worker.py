"""What runs in a worker process (a local spawned process or a Ray task): one stage, start to finish.

The worker sets its thread budget before the stage module imports torch, takes the work directory's run lock (an
orphaned worker of a killed driver may still hold it), runs the stage, hashes its output and returns it. It never
writes the registry.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stages.base import InputArtifact, StageConfig, StageOutput

_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS")
KEEP_ON_FRESH = ("run.lock", "state.json", "worker.log")


@dataclass
class StageTask:
    stage_id: str
    kind: str
    stage_path: str  # "module:Class", so plugin kinds need no registration inside the worker
    config: StageConfig
    inputs: dict[str, InputArtifact | list[InputArtifact]]
    workdir: str
    num_threads: int = 1
    fresh: bool = False  # --force: forget any checkpoint of an earlier attempt


@dataclass
class TaskResult:
    stage_id: str
    ok: bool
    output: StageOutput | None = None
    digest: str = ""
    error: str = ""  # one line
    traceback: str = ""
    seconds: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


def input_artifact(rec) -> InputArtifact:
    """A registry record (`registry.ArtifactRecord`) as the input a stage reads (the registry imports no stage)."""
    return InputArtifact(name=rec.name, version=rec.version, kind=rec.kind, path=Path(rec.path),
                         terrains=tuple(rec.terrains), content_key=rec.content_key, env_spec=dict(rec.env_spec),
                         metadata=dict(rec.metadata))


def set_thread_budget(n: int) -> None:
    for var in _THREAD_VARS:
        os.environ[var] = str(n)
    if "torch" in sys.modules:  # a reused (Ray) worker may have imported torch already
        sys.modules["torch"].set_num_threads(n)


def _watch_parent() -> None:
    """Exit when the driver dies: an orphan would keep training on a work directory nobody will register."""
    parent = os.getppid()

    def loop() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=loop, daemon=True, name="parkour-parent-watch").start()


def _prepare(workdir: Path, fresh: bool) -> None:
    for tmp in workdir.rglob("*.tmp"):  # an atomic write a kill or a full disk cut short; we hold the run lock
        tmp.unlink(missing_ok=True)
    if fresh:
        for p in workdir.iterdir():
            if p.name not in KEEP_ON_FRESH:
                shutil.rmtree(p) if p.is_dir() else p.unlink()
    out = workdir / "output"
    if out.exists():  # finished files are only ever those of the attempt that returns
        shutil.rmtree(out)


def run_task(task: StageTask) -> TaskResult:
    from orchestrator.context import WorkerContext
    from registry.locks import FileLock
    from registry.contract import dir_digest
    from stages.base import _load

    start = time.monotonic()
    workdir = Path(task.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    lock = FileLock(workdir / "run.lock")
    try:
        lock.acquire()
        _prepare(workdir, task.fresh)
        resumed_at = _resumed_at(workdir)
        set_thread_budget(task.num_threads)
        stage_cls = _load(task.stage_path)
        set_thread_budget(task.num_threads)
        ctx = WorkerContext(workdir, task.inputs, task.num_threads, task.stage_id)
        output = stage_cls(task.config).run(ctx)
        if not isinstance(output, StageOutput):
            raise TypeError(f"{task.stage_path}.run() returned {type(output).__name__}, not StageOutput")
        declared = task.config.output_kind()  # what the loader checked the pipeline's inputs against
        if declared and output.kind != declared:
            raise TypeError(f"{task.stage_path}.run() returned a {output.kind} artifact; its config declares "
                            f"{declared}")
        if not Path(output.path).is_dir():
            raise FileNotFoundError(f"stage output directory {output.path} does not exist")
        # torch's reductions split by thread: a rerun reproduces these files bit for bit only at this count
        output.metadata.setdefault("num_threads", task.num_threads)
        if resumed_at:  # not bit-identical to an uninterrupted run: the record says so
            output.metadata.setdefault("resumed_at_iteration", resumed_at)
        return TaskResult(task.stage_id, True, output=output, digest=dir_digest(output.path),
                          seconds=time.monotonic() - start)
    except BaseException as e:  # noqa: BLE001 — reported to the driver, which decides
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        error = diverged(e, workdir) or f"{type(e).__name__}: {first}".rstrip(": ")
        return TaskResult(task.stage_id, False, error=error, traceback=traceback.format_exc(),
                          seconds=time.monotonic() - start)
    finally:
        lock.release()


_INVALID = re.compile(r"Expected parameter (\w+) .* of distribution (\w+)|(\w+) expects all elements of (\w+)")


def diverged(e: BaseException, workdir: Path) -> str:
    """A training that diverged, said as such: torch's distribution check (an action std < 0 or NaN) names the
    quantity; the iteration is the one after the last the stage logged (metrics.jsonl)."""
    m = _INVALID.search(str(e))
    if not m:
        return ""
    quantity = f"{m[2]} {m[1]}" if m[1] else f"{m[3]} {m[4]}"
    quantity = {"Normal scale": "the action std", "Normal loc": "the action mean", "normal std": "the action std"
                }.get(quantity, quantity)
    steps = [json.loads(line)["step"] for line in _lines(workdir / "metrics.jsonl")]
    return (f"training diverged at iteration {max(steps, default=0) + 1}: {quantity} is NaN or out of range "
            f"({type(e).__name__})")


def _resumed_at(workdir: Path) -> int:
    """The iterations an earlier attempt logged, when it left a checkpoint this attempt resumes from; else 0."""
    from orchestrator.context import CHECKPOINT_FILE

    if not (workdir / CHECKPOINT_FILE).exists():
        return 0
    return max((json.loads(line)["step"] for line in _lines(workdir / "metrics.jsonl")), default=0)


def _lines(path: Path) -> list[str]:
    try:
        return [ln for ln in path.read_text().splitlines() if ln.startswith("{") and ln.endswith("}")]
    except OSError:
        return []


def process_main(task: StageTask, conn) -> None:
    """Entry point of a local worker process: output to worker.log, result back through the pipe."""
    _watch_parent()
    log = open(Path(task.workdir) / "worker.log", "ab", buffering=0)
    os.dup2(log.fileno(), 1)
    os.dup2(log.fileno(), 2)
    sys.stdout = open(1, "w", buffering=1, closefd=False)
    sys.stderr = open(2, "w", buffering=1, closefd=False)
    result = run_task(task)
    if result.traceback:
        print(result.traceback, file=sys.stderr)
    conn.send(result)
    conn.close()
