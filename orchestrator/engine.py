"""The driver: walks the DAG, reuses cached artifacts, dispatches the rest to an executor, and is the only process
that writes the registry (one MLflow run per stage, nested under one pipeline run).

Two drivers on one store coordinate through per-key claim locks: the second waits for the first's stage and then
finds it cached. A stage that fails or is killed keeps its work directory, so the next run resumes it from its
checkpoint; the other stages' artifacts are registered as they finish.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from orchestrator.context import read_curves, read_params, read_progress, write_json_atomic
from orchestrator.display import Display, NullDisplay
from orchestrator.errors import PipelineError
from orchestrator.executors import make_executor
from orchestrator.expand import group_metadata, without
from orchestrator.plan import Blocked, flat_records, resolve_inputs, stage_key, workdir
from orchestrator.schema import Pipeline, Stage, StageRef
from orchestrator.worker import StageTask, TaskResult, input_artifact
from registry.gc import DRIVER_TAG, driver_alive, driver_id
from registry.locks import FileLock, is_locked
from registry.mirror import flatten_params
from registry.record import ArtifactRecord
from registry.store import Registry, RegistryError
from stages.base import STAGE_KINDS, input_kind_error

POLL_S = 0.5
SETTLED = "settled"  # what Engine._examine says of a stage whose outcome it recorded without running it
DISK_LOW = 4 << 20  # bytes free below which a failed stage blames the disk


@dataclass
class StageOutcome:
    id: str
    kind: str
    status: str  # cached | done | failed | blocked | interrupted
    artifact: str | None = None
    key: str | None = None
    error: str = ""
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class RunReport:
    pipeline: str
    stages: list[StageOutcome] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(s.status in ("cached", "done") for s in self.stages)

    def to_json(self) -> dict[str, Any]:
        return {"pipeline": self.pipeline, "ok": self.ok, "stages": [s.to_json() for s in self.stages]}


@dataclass
class _Running:
    stage: Stage
    key: str
    inputs: dict[str, Any]
    claim: FileLock
    run_id: str
    started: float


class Engine:
    def __init__(self, pipeline: Pipeline, registry: Registry | None = None, display: Display | None = None):
        self.pipeline = pipeline
        self.registry = registry or Registry()
        self.display = display or NullDisplay()
        self._pipeline_run: str | None = None

    # -- MLflow mirroring (driver only, under the registry lock) ----------------------------------------------------
    def _start_stage_run(self, st: Stage, key: str, task: StageTask) -> str:
        with self.registry.writing() as m:
            if self._pipeline_run is None:
                self._pipeline_run = m.start_run(self.pipeline.name, self.pipeline.name,
                                                 tags={"parkour.pipeline": self.pipeline.file,
                                                       DRIVER_TAG: driver_id()},
                                                 params={"file": self.pipeline.file})
            for stale in m.client.search_runs([m.experiment_id(self.pipeline.name)], "attributes.status = 'RUNNING'"):
                tags = stale.data.tags
                dead = tags.get("parkour.content_key") == key or (  # an earlier attempt: we hold its claim now
                    DRIVER_TAG in tags and driver_alive(tags[DRIVER_TAG]) is False)  # a pipeline run whose driver died
                if dead and stale.info.run_id != self._pipeline_run:
                    m.end_run(stale.info.run_id, "KILLED")
            return m.start_run(self.pipeline.name, st.id, parent_run_id=self._pipeline_run,
                               tags={"parkour.stage_kind": st.kind, "parkour.content_key": key,
                                     "parkour.num_threads": str(task.num_threads),
                                     # the MLflow UI groups runs by a tag: a replicate group's seeds together
                                     **({"parkour.group": st.group, "parkour.seed": str(st.seed)} if st.group
                                        else {})},
                               params=flatten_params(st.config.model_dump(mode="json")))

    def _mirror_logs(self, run_id: str, wd: Path, status: str) -> None:
        with self.registry.writing() as m:
            m.log_curves(run_id, read_curves(wd))
            params = read_params(wd)
            if params:
                m.log_params(run_id, {f"stage.{k}": v for k, v in params.items()})
            if (wd / "worker.log").exists():
                m.client.log_artifact(run_id, str(wd / "worker.log"))
            m.end_run(run_id, status)

    # -- one finished task -----------------------------------------------------------------------------------------
    def _finish(self, r: _Running, result: TaskResult) -> tuple[StageOutcome, ArtifactRecord | None]:
        st, wd = r.stage, workdir(self.registry, r.key)
        out = StageOutcome(st.id, st.kind, "failed", key=r.key, seconds=time.time() - r.started)
        rec = None
        try:
            if result.ok:
                rec = self._register(r, result)
                out.artifact, out.status = rec.ref, "done"
            else:
                out.error = result.error + self._disk_hint()
        except Exception as e:  # noqa: BLE001 — a registry failure fails this stage, not the run
            out.error = f"registering failed: {type(e).__name__}: {e}"
        try:
            if out.status != "done":
                write_json_atomic(wd / "state.json", {"state": "failed", "error": out.error, "time": time.time(),
                                                      "log": str(wd / "worker.log")})
            self._mirror_logs(r.run_id, wd, "FINISHED" if out.status == "done" else "FAILED")
        except Exception as e:  # noqa: BLE001 — curves are a mirror; the artifact (or the failure) stands
            self.display.event(st.id, "warning", f"mirroring logs to MLflow failed: {e}")
        finally:
            if out.status == "done":
                shutil.rmtree(wd, ignore_errors=True)  # registered: a forced rerun must start fresh
            r.claim.release()
        return out, rec

    def _disk_hint(self) -> str:
        """A stage that failed on a (nearly) full disk says so: its own error is often a side effect (no log, a
        worker that could not even report)."""
        try:
            free = shutil.disk_usage(self.registry.home).free
        except OSError:
            return ""
        return f" (the disk holding {self.registry.home} is full: {free // 1024} kB free)" if free < DISK_LOW else ""

    def _register(self, r: _Running, result: TaskResult) -> ArtifactRecord:
        st, output = r.stage, result.output
        rec = self.registry.register(name=st.artifact_name, output=output, content_key=r.key, digest=result.digest,
                                     parents=flat_records(r.inputs), config=st.config.model_dump(mode="json"),
                                     stage_kind=st.kind, stage_id=st.id, pipeline=self.pipeline.name,
                                     run_id=r.run_id, group=group_metadata(st))
        if output.kind == "evaluation":
            with self.registry.writing() as m:
                m.log_artifacts(r.run_id, Path(output.path), "evaluation")
        for ref, metrics in (output.metadata.get("policy_metrics") or {}).items():
            self.registry.attach_metrics(ref, metrics, run_id=r.run_id)
        return rec

    # -- the loop ----------------------------------------------------------------------------------------------------
    def run(self, executor: str | None = None, force: set[str] | frozenset[str] = frozenset()) -> RunReport:
        p = self.pipeline
        unknown = set(force) - set(p.stages)
        if unknown:
            raise KeyError(f"--force: no stage {', '.join(sorted(unknown))} in {p.file}")
        self.check_registry_inputs()
        self.registry.check_usable()
        kind = executor or p.executor.kind
        pool = None
        outcomes: dict[str, StageOutcome] = {}
        records: dict[str, ArtifactRecord] = {}
        keys: dict[str, str] = {}
        running: dict[str, _Running] = {}
        pending = list(p.order)
        try:
            while pending or running:
                ready = []
                for sid in list(pending):
                    step = self._examine(sid, force, outcomes, records, keys)
                    if step == SETTLED:
                        pending.remove(sid)
                    elif step is not None:
                        ready.append(step)
                if ready:
                    if pool is None:
                        pool = make_executor(kind, p.executor.threads, p.executor.max_workers, p.executor.address)
                    for st, key, inputs, lock, threads in self._claim(ready, pool, force, records, outcomes):
                        pending.remove(st.id)
                        running[st.id] = self._dispatch(st, key, inputs, lock, threads, pool, force)
                    pending = [s for s in pending if s not in outcomes]  # found cached once claimed
                if not running:
                    if pending and not ready:
                        break  # nothing can make progress (cannot happen in a checked DAG)
                    if ready:
                        time.sleep(POLL_S)  # waiting for another driver's claim
                    continue
                for result in pool.poll(POLL_S):
                    r = running.pop(result.stage_id)
                    self._show_progress(r)  # its last report (before _finish clears the work directory)
                    o, rec = self._finish(r, result)
                    outcomes[r.stage.id] = o
                    if rec is not None:
                        records[r.stage.id] = rec
                    self.display.event(r.stage.id, o.status, o.artifact or o.error)
                for r in running.values():
                    self._show_progress(r)
        except KeyboardInterrupt:
            self._interrupt(pool, running, outcomes)
            raise
        finally:
            if pool is not None:
                pool.shutdown()
            self._end_pipeline_run(outcomes)
        for sid in pending:  # only reachable if the loop broke
            outcomes.setdefault(sid, StageOutcome(sid, p.stages[sid].kind, "blocked", error="unreachable"))
        return RunReport(p.name, [outcomes[s] for s in p.order if s in outcomes])

    def _examine(self, sid: str, force, outcomes: dict[str, StageOutcome], records: dict[str, ArtifactRecord],
                 keys: dict[str, str]):
        """What a pending stage does now: None (it waits for an upstream stage), SETTLED (its outcome is recorded
        here: blocked by an upstream failure or an input, failed on a damaged artifact, or cached), or the
        (stage, key, inputs) to run."""
        st = self.pipeline.stages[sid]
        bad = [u for u in st.upstream() if u in outcomes and outcomes[u].status not in ("cached", "done")]
        lost = {u for u in bad if u in st.gathered}  # a failed seed of a whole group: the rest are read, incomplete
        if len(bad) > len(lost):
            first = next(u for u in bad if u not in lost)
            return self._settle(StageOutcome(sid, st.kind, "blocked", error=f"needs {first} "
                                             f"({outcomes[first].status})"), outcomes)
        if not all(u in records or u in lost for u in st.upstream()):
            return None
        if lost:
            st = without(st, lost)
            if isinstance(st, str):
                return self._settle(StageOutcome(sid, self.pipeline.stages[sid].kind, "blocked", error=st), outcomes)
        try:
            inputs = resolve_inputs(st, self.registry, records)
        except Blocked as e:
            return self._settle(StageOutcome(sid, st.kind, "blocked", error=str(e)), outcomes)
        keys[sid] = key = keys.get(sid) or stage_key(st, inputs)
        rec = None if sid in force else self.registry.find(key, name=st.artifact_name)
        problem = self.registry.damage(rec, pipeline_file=self.pipeline.file) if rec is not None else ""
        if problem:  # not rebuilt behind the user's back: hours at paper scale, and it says why
            return self._settle(StageOutcome(sid, st.kind, "failed", artifact=rec.ref, key=key, error=problem),
                                outcomes)
        if rec is not None:
            self._drop_leftover_workdir(key)
            records[sid] = rec = self._own_name(st, rec, inputs)
            return self._settle(StageOutcome(sid, st.kind, "cached", artifact=rec.ref, key=key), outcomes, rec.ref)
        return st, key, inputs

    def _settle(self, outcome: StageOutcome, outcomes: dict[str, StageOutcome], shown: str | None = None) -> str:
        """Record a stage's outcome reached without running it, and show it."""
        outcomes[outcome.id] = outcome
        self.display.event(outcome.id, outcome.status, outcome.error if shown is None else shown)
        return SETTLED

    def _show_progress(self, r: _Running) -> None:
        prog = read_progress(workdir(self.registry, r.key))
        if prog:
            self.display.progress(r.stage.id, prog["step"], prog["total"], prog.get("fields", {}))

    def _drop_leftover_workdir(self, key: str) -> None:
        """A registered stage's work directory (the driver died between registering and cleaning up)."""
        wd = workdir(self.registry, key)
        if wd.is_dir() and not is_locked(self.registry.home / "locks" / f"{key}.lock"):
            shutil.rmtree(wd, ignore_errors=True)

    def _own_name(self, st: Stage, rec: ArtifactRecord, inputs) -> ArtifactRecord:
        """A cached artifact another pipeline (another name_prefix) registered: shared, and registered under this
        stage's name too, so this pipeline's report, lineage and refs find it by its own name."""
        if rec.name == st.artifact_name:
            return rec
        linked = self.registry.link(rec, name=st.artifact_name, parents=flat_records(inputs), stage_id=st.id,
                                    pipeline=self.pipeline.name, group=group_metadata(st))
        self.display.event(st.id, "cached", f"{linked.ref} (the artifact of {rec.ref})")
        return linked

    def check_registry_inputs(self) -> None:
        """Every registry ref an input names exists and is a kind that input takes, before any work: a typo in a ref
        fails with its file:line instead of after hours of the stages before it. (Damage is checked per stage.)"""
        for sid in self.pipeline.order:
            st = self.pipeline.stages[sid]
            for name, value in st.inputs.items():
                for ref in value if isinstance(value, list) else [value]:
                    if isinstance(ref, StageRef):
                        continue
                    try:
                        rec = self.registry.resolve(ref)
                    except RegistryError as e:
                        raise PipelineError(str(e), st.where.get(name, self.pipeline.file), None,
                                            f"stages.{sid}.inputs.{name}") from None
                    wrong = input_kind_error(st.kind, name, rec.ref, rec.kind)
                    if wrong:
                        raise PipelineError(wrong, st.where.get(name, self.pipeline.file), None,
                                            f"stages.{sid}.inputs.{name}")

    def _claim(self, ready, pool, force, records, outcomes):
        """Take the stages that fit now: claim each key (another driver may be running it), share free threads."""
        claimed = []
        for st, key, inputs in ready:
            if len(claimed) >= pool.free_slots():
                break
            lock = FileLock(self.registry.home / "locks" / f"{key}.lock")
            if not lock.acquire(blocking=False):
                self.display.event(st.id, "waiting", "another pipeline run is building it")
                continue
            rec = None if st.id in force else self.registry.find(key, search_mirror=True, name=st.artifact_name)
            if rec is not None:  # finished meanwhile
                lock.release()
                rec = self._own_name(st, rec, inputs)
                records[st.id] = rec
                outcomes[st.id] = StageOutcome(st.id, st.kind, "cached", artifact=rec.ref, key=key)
                self.display.event(st.id, "cached", rec.ref)
                continue
            claimed.append((st, key, inputs, lock))
        free = pool.free_threads()
        out = []
        left = sum(not st.config.LIGHT for st, *_ in claimed)  # stages still to be given a share
        for st, key, inputs, lock in claimed:
            if st.config.LIGHT:  # one thread of its own, outside the shares (LocalExecutor does not count it)
                out.append((st, key, inputs, lock, st.threads or 1))
                continue
            share = max(1, free // left) if pool.name == "local" else 1
            left -= 1
            want = min(st.threads or share, pool.threads)
            if pool.name == "local" and want > free and pool.running():
                lock.release()  # not enough threads free: retry when something finishes
                continue
            free -= want
            out.append((st, key, inputs, lock, want))
        return out

    def _dispatch(self, st: Stage, key: str, inputs, lock: FileLock, threads: int, pool, force) -> _Running:
        wd = workdir(self.registry, key)
        wd.mkdir(parents=True, exist_ok=True)
        task = StageTask(stage_id=st.id, kind=st.kind, stage_path=STAGE_KINDS[st.kind][0], config=st.config,
                         inputs={n: [input_artifact(r) for r in v] if isinstance(v, list) else input_artifact(v)
                                 for n, v in inputs.items()},
                         workdir=str(wd), num_threads=threads, fresh=st.id in force)
        try:
            run_id = self._start_stage_run(st, key, task)
            info = pool.submit(task)
        except BaseException:
            lock.release()
            raise
        write_json_atomic(wd / "state.json", {"state": "running", "stage": st.id, "pipeline": self.pipeline.file,
                                              "time": time.time(), "threads": threads, **info})
        self.display.event(st.id, "running", f"{threads} thread(s)")
        return _Running(st, key, inputs, lock, run_id, time.time())

    def _interrupt(self, pool, running: dict[str, _Running], outcomes) -> None:
        if pool is not None:
            pool.shutdown()
        for sid, r in running.items():
            wd = workdir(self.registry, r.key)
            write_json_atomic(wd / "state.json", {"state": "interrupted", "time": time.time()})
            outcomes[sid] = StageOutcome(sid, r.stage.kind, "interrupted", key=r.key)
            try:
                self._mirror_logs(r.run_id, wd, "KILLED")
            except Exception:  # noqa: BLE001 — best effort on the way out; the checkpoint is what matters
                pass
            finally:
                r.claim.release()

    def _end_pipeline_run(self, outcomes: dict[str, StageOutcome]) -> None:
        if self._pipeline_run is None:
            return
        ok = all(o.status in ("cached", "done") for o in outcomes.values())
        try:
            with self.registry.writing() as m:
                m.client.set_tag(self._pipeline_run, "parkour.summary",
                                 json.dumps({o.id: o.status for o in outcomes.values()})[:5000])
                m.end_run(self._pipeline_run, "FINISHED" if ok else "FAILED")
        except RegistryError as e:  # a mirror: the artifacts stand; `registry gc` closes the run later
            self.display.event(self.pipeline.name, "warning", f"closing the MLflow pipeline run failed: {e}")
        self._pipeline_run = None

