"""Executors: where stages run. The driver submits StageTasks and polls for TaskResults; it stays the only registry
writer whichever executor runs the work.

- `LocalExecutor`: one spawned process per stage (a fresh interpreter: no forked MLflow/torch threads; a killed worker
  fails its stage alone, where a broken process pool would fail them all), at most `max_workers` at a time, sharing
  `threads` CPU threads.
- `RayExecutor`: each stage a Ray task with `num_cpus` = its thread budget, on `$RAY_ADDRESS` or a local cluster. The
  work directories must be on a filesystem the Ray nodes share with the driver (as `$PARKOUR_HOME` is on one machine).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from multiprocessing.connection import wait
from typing import Any

from orchestrator.worker import StageTask, TaskResult, process_main, run_task


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


class LocalExecutor:
    name = "local"

    def __init__(self, threads: int | None = None, max_workers: int | None = None):
        self.threads = threads or cpu_count()
        self.max_workers = max_workers or self.threads
        self._ctx = mp.get_context("spawn")
        self._running: dict[str, tuple[Any, Any, int]] = {}  # id -> (process, conn, threads)

    def free_threads(self) -> int:
        return self.threads - sum(t for _, _, t in self._running.values())

    def free_slots(self) -> int:
        return self.max_workers - len(self._running)

    def submit(self, task: StageTask) -> dict[str, Any]:
        recv, send = self._ctx.Pipe(duplex=False)
        proc = self._ctx.Process(target=process_main, args=(task, send), name=f"parkour-{task.stage_id}", daemon=False)
        proc.start()
        send.close()
        self._running[task.stage_id] = (proc, recv, 0 if task.config.LIGHT else task.num_threads)
        return {"pid": proc.pid}

    def poll(self, timeout: float) -> list[TaskResult]:
        if not self._running:
            time.sleep(timeout)
            return []
        sentinels = {p.sentinel: sid for sid, (p, _, _) in self._running.items()}
        conns = {c: sid for sid, (_, c, _) in self._running.items()}
        ready = wait([*sentinels, *conns], timeout=timeout)
        done = {sentinels.get(r) or conns.get(r) for r in ready}
        results = []
        for sid in done:
            proc, conn, _ = self._running[sid]
            result = None
            try:
                if conn.poll(0.1 if not proc.is_alive() else 5.0):
                    result = conn.recv()
            except (EOFError, OSError):
                result = None
            proc.join(timeout=30)
            if result is None:
                code = proc.exitcode
                why = f"killed by {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"
                result = TaskResult(sid, False, error=f"worker process died ({why}); it resumes from its last "
                                                      f"checkpoint at the next run")
            conn.close()
            del self._running[sid]
            results.append(result)
        return results

    def running(self) -> list[str]:
        return list(self._running)

    def shutdown(self) -> None:
        for proc, conn, _ in self._running.values():
            if proc.is_alive():
                proc.terminate()
        for proc, conn, _ in self._running.values():
            proc.join(timeout=10)
            if proc.is_alive():
                proc.kill()
            conn.close()
        self._running.clear()


def _ray_run(task: StageTask) -> TaskResult:
    return run_task(task)


class RayExecutor:
    name = "ray"

    def __init__(self, address: str | None = None):
        import ray

        if not ray.is_initialized():
            ray.init(address=address or os.environ.get("RAY_ADDRESS") or None, include_dashboard=False,
                     log_to_driver=False, configure_logging=False)
        self._ray = ray
        self._remote = ray.remote(max_retries=0)(_ray_run)
        self.threads = int(ray.cluster_resources().get("CPU", 1))
        self.max_workers = 10**6  # Ray queues what does not fit
        self._running: dict[Any, tuple[str, int]] = {}

    def free_threads(self) -> int:
        return 10**6  # Ray's scheduler places tasks by num_cpus

    def free_slots(self) -> int:
        return 10**6

    def submit(self, task: StageTask) -> dict[str, Any]:
        ref = self._remote.options(num_cpus=task.num_threads, name=f"parkour-{task.stage_id}").remote(task)
        self._running[ref] = (task.stage_id, task.num_threads)
        return {}

    def poll(self, timeout: float) -> list[TaskResult]:
        if not self._running:
            time.sleep(timeout)
            return []
        ready, _ = self._ray.wait(list(self._running), num_returns=len(self._running), timeout=timeout)
        results = []
        for ref in ready:
            sid, _ = self._running.pop(ref)
            try:
                results.append(self._ray.get(ref))
            except Exception as e:  # noqa: BLE001 — a crashed worker or a lost node
                first = (str(e).strip().splitlines() or [""])[0]
                results.append(TaskResult(sid, False, error=f"ray task failed: {type(e).__name__}: {first}"))
        return results

    def running(self) -> list[str]:
        return [sid for sid, _ in self._running.values()]

    def shutdown(self) -> None:
        for ref in list(self._running):
            self._ray.cancel(ref, force=True)
        self._running.clear()


def make_executor(kind: str, threads: int | None = None, max_workers: int | None = None,
                  address: str | None = None) -> LocalExecutor | RayExecutor:
    if kind == "ray":
        return RayExecutor(address=address)
    if kind == "local":
        return LocalExecutor(threads=threads, max_workers=max_workers)
    raise ValueError(f"unknown executor {kind!r}: expected local or ray")
