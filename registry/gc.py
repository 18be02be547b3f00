"""`parkour registry gc`: what a crash leaves in a store, found and (unless `dry_run`) removed, under the registry lock.

- work directories of stages that are registered (the driver died between registering and cleaning up);
- temporary files of an interrupted atomic write (`*.tmp`, a half-created MLflow database) in directories no live
  process holds;
- MLflow LoggedModels that never became a version (PENDING or FAILED: files cut short; READY without a version: a
  crash between the two calls) and their files; MLflow runs left RUNNING by a driver that is gone.

Work directories of stages that are not registered hold resumable checkpoints: reported, removed only with `work`.
"""

from __future__ import annotations

import os
import shutil
import socket
from dataclasses import dataclass, field
from pathlib import Path

from registry.home import is_embedded
from registry.locks import is_locked
from registry.mirror import local_path

DRIVER_TAG = "parkour.driver"  # host:pid of the driver that started a pipeline run


def driver_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def driver_alive(driver: str) -> bool | None:
    """Whether the driver `host:pid` still runs; None when it ran on another host (cannot tell)."""
    host, _, pid = driver.rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return None
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@dataclass
class Debris:
    removed: list[str] = field(default_factory=list)  # what was (or, dry run, would be) removed or closed
    kept: list[str] = field(default_factory=list)  # found but kept, with why

    def to_json(self) -> dict:
        return {"removed": self.removed, "kept": self.kept}


def _rm(path: Path, dry_run: bool) -> None:
    if not dry_run:
        shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink(missing_ok=True)


def collect(registry, dry_run: bool = False, work: bool = False) -> Debris:
    out = Debris()
    home = registry.home
    with registry.lock:
        keys = {r.content_key for r in registry.index.list()}
        for wd in sorted((home / "work").glob("*")) if (home / "work").is_dir() else []:
            if is_locked(home / "locks" / f"{wd.name}.lock") or is_locked(wd / "run.lock"):
                out.kept.append(f"{wd} (a stage is running there)")
                continue
            if wd.name in keys or work:
                _rm(wd, dry_run)
                out.removed.append(f"{wd} ({'a registered' if wd.name in keys else 'an unfinished'} stage's work)")
                continue
            out.kept.append(f"{wd} (an unfinished stage's work: resumable; --work removes it)")
            for tmp in wd.rglob("*.tmp"):
                _rm(tmp, dry_run)
                out.removed.append(f"{tmp} (an interrupted write)")
        for tmp in [*home.glob(".*.tmp"), *home.glob(".*.init")]:
            _rm(tmp, dry_run)
            out.removed.append(f"{tmp} (an interrupted write)")
        if (home / "mlflow.db").is_file() and is_embedded():
            _mlflow(registry, out, dry_run)
    return out


def _mlflow(registry, out: Debris, dry_run: bool) -> None:
    from mlflow.entities import ViewType

    client = registry.mirror.client
    experiments = [e.experiment_id for e in client.search_experiments(view_type=ViewType.ALL)]
    referenced = {v.source.removeprefix("models:/") for v in client.search_model_versions("")}
    referenced |= {r.model_id for r in registry.index.list() if r.model_id}
    for model in _all(lambda token: client.search_logged_models(experiments, page_token=token)):
        status = str(model.status).rsplit(".", 1)[-1]
        if model.model_id in referenced:
            continue
        files = local_path(model.artifact_location)
        if not dry_run:
            if files is not None and files.is_dir():
                shutil.rmtree(files.parent if files.name == "artifacts" else files, ignore_errors=True)
            client.delete_logged_model(model.model_id)
        out.removed.append(f"MLflow model {model.model_id} of {model.name} ({status}, no version)")
    for run in _all(lambda token: client.search_runs(experiments, "attributes.status = 'RUNNING'",
                                                     page_token=token)):
        tags = run.data.tags
        key, driver = tags.get("parkour.content_key"), tags.get(DRIVER_TAG)
        if key:
            gone = not is_locked(registry.home / "locks" / f"{key}.lock")
        elif driver:
            gone = driver_alive(driver) is False
        else:
            gone = False
        name = f"MLflow run {run.info.run_id} ({run.info.run_name})"
        if gone:
            if not dry_run:
                client.set_terminated(run.info.run_id, status="KILLED")
            out.removed.append(f"{name}: RUNNING, its process is gone -> KILLED")
        else:
            out.kept.append(f"{name}: RUNNING{'' if key or driver else ' (no driver recorded)'}")


def _all(page):
    token = None
    while True:
        batch = page(token)
        yield from batch
        token = getattr(batch, "token", None)
        if not token:
            return
