"""The MLflow side of the registry: LoggedModels, registered model versions, aliases, runs and curves.

Only the driver calls this, holding the registry lock (SQLite locks under concurrent writers). `mlflow` is imported
here lazily: it costs 1–2 s, which a fully cached pipeline run never pays.

MLflow 3 facts this relies on: `register_model("runs:/…")` fails, so an artifact goes
`create_logged_model` → `log_model_artifacts` → `finalize_logged_model(READY)` → `create_model_version(source=
"models:/<model_id>")`; the registry store resolves `models:/` through the *global* tracking URI, so that is set.
"""

from __future__ import annotations

import json
import logging
import os
import sqlite3
from contextlib import nullcontext
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlparse

STORE_FILE = "store.json"
# MLflow's columns holding absolute artifact locations (rewritten when the store moves)
_LOCATIONS = (("experiments", "artifact_location"), ("runs", "artifact_uri"), ("logged_models", "artifact_location"),
              ("model_versions", "storage_location"))
_TAG_LIMIT = 5000  # MLflow tag values are bounded; longer JSON is stored in our index only


def _flat(prefix: str, value: Any, out: dict[str, str]) -> dict[str, str]:
    if isinstance(value, dict):
        for k, v in value.items():
            _flat(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = json.dumps(value) if isinstance(value, (list, tuple)) else str(value)
    return out


def flatten_params(config: dict[str, Any]) -> dict[str, str]:
    """Nested config → MLflow params (`a.b.c` keys, values ≤ 6000 chars)."""
    return {k: v[:6000] for k, v in _flat("", config, {}).items()}


def local_path(uri: str) -> Path | None:
    parsed = urlparse(uri)
    if parsed.scheme in ("", "file"):
        return Path(unquote(parsed.path))
    return None


class MlflowMirror:
    def __init__(self, tracking_uri: str, artifact_root: Path | None, lock=None):
        self.tracking_uri = tracking_uri
        self.artifact_root = artifact_root  # None: let the (shared) server choose
        self.lock = lock if lock is not None else nullcontext()
        self._client = None
        self._experiments: dict[str, str] = {}

    def _create_sqlite_store(self) -> None:
        """MLflow's schema migrations are not atomic: a run interrupted while creating the store would leave a
        half-migrated database that every later run trips over. Create it aside and move it into place."""
        if not self.tracking_uri.startswith("sqlite:///"):
            return
        db = Path(self.tracking_uri.removeprefix("sqlite:///"))
        with self.lock:
            if db.exists():
                return
            db.parent.mkdir(parents=True, exist_ok=True)
            for stale in db.parent.glob(f".{db.name}.*.init"):  # left by a killed creator
                stale.unlink(missing_ok=True)
            tmp = db.with_name(f".{db.name}.{os.getpid()}.init")
            from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

            root = (self.artifact_root or db.parent / "artifacts").as_uri()
            SqlAlchemyStore(f"sqlite:///{tmp}", root).engine.dispose()
            os.replace(tmp, db)

    def _relocate(self) -> None:
        """MLflow keeps absolute artifact locations (experiments, runs, logged models, versions): after `mv` or a copy
        of `$PARKOUR_HOME` they name the old place, where new versions would be written. `store.json` records the
        artifact root the database was last used at; when it differs, every location under the old root is rewritten
        to the new one (under the registry lock, in one transaction)."""
        if not self.tracking_uri.startswith("sqlite:///") or self.artifact_root is None:
            return
        db = Path(self.tracking_uri.removeprefix("sqlite:///"))
        marker, new = db.parent / STORE_FILE, self.artifact_root.as_uri()
        try:
            if json.loads(marker.read_text()).get("artifact_root") == new:
                return
        except (OSError, ValueError):
            pass
        with self.lock:
            conn = sqlite3.connect(db, timeout=60.0)
            try:
                with conn:
                    olds = {r[0] for r in conn.execute("select artifact_location from experiments where "
                                                       "experiment_id <> '0' and artifact_location <> ?", (new,))}
                    for old in olds:
                        if not old.startswith("file://"):
                            continue
                        for table, col in _LOCATIONS:
                            conn.execute(f"update {table} set {col} = ? || substr({col}, ?) where {col} = ? "
                                         f"or substr({col}, 1, ?) = ?", (new, len(old) + 1, old, len(old) + 1,
                                                                         old + "/"))
            finally:
                conn.close()
            tmp = marker.with_name(f".{marker.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"artifact_root": new}) + "\n")
            os.replace(tmp, marker)

    @property
    def client(self):
        import mlflow
        from mlflow import MlflowClient

        # Global, because the SQLAlchemy registry store resolves `models:/<id>` with a default MlflowClient(). The
        # registry URI is left unset so that a plain MlflowClient(tracking_uri=...) derives it from its own argument.
        mlflow.set_tracking_uri(self.tracking_uri)
        if self._client is None:
            logging.getLogger("mlflow").setLevel(logging.WARNING)
            logging.getLogger("alembic").setLevel(logging.WARNING)
            # it logs each database error with its traceback before raising it; Registry.writing says it in one line
            logging.getLogger("mlflow.store.db.utils").setLevel(logging.CRITICAL)
            self._create_sqlite_store()
            self._relocate()
            self._client = MlflowClient(tracking_uri=self.tracking_uri, registry_uri=self.tracking_uri)
        return self._client

    def experiment_id(self, name: str) -> str:
        if name not in self._experiments:
            exp = self.client.get_experiment_by_name(name)
            if exp is None:
                location = self.artifact_root.as_uri() if self.artifact_root else None
                self._experiments[name] = self.client.create_experiment(name, artifact_location=location)
            else:
                self._experiments[name] = exp.experiment_id
        return self._experiments[name]

    # -- runs ----------------------------------------------------------------------------------------------------
    def start_run(self, experiment: str, run_name: str, parent_run_id: str | None = None,
                  tags: dict[str, str] | None = None, params: dict[str, str] | None = None) -> str:
        from mlflow.entities import Param

        tags = {"mlflow.runName": run_name, **(tags or {})}
        if parent_run_id:
            tags["mlflow.parentRunId"] = parent_run_id
        run = self.client.create_run(self.experiment_id(experiment), run_name=run_name, tags=tags)
        if params:
            items = [Param(k, v) for k, v in params.items()]
            for i in range(0, len(items), 100):
                self.client.log_batch(run.info.run_id, params=items[i:i + 100])
        return run.info.run_id

    def end_run(self, run_id: str, status: str = "FINISHED") -> None:
        self.client.set_terminated(run_id, status=status)

    def log_params(self, run_id: str, params: dict[str, Any]) -> None:
        from mlflow.entities import Param

        items = [Param(k, v) for k, v in flatten_params(params).items()]
        for i in range(0, len(items), 100):
            self.client.log_batch(run_id, params=items[i:i + 100])

    def log_curves(self, run_id: str, rows: list[tuple[str, float, int, int]]) -> None:
        """rows: (key, value, step, timestamp_ms)."""
        from mlflow.entities import Metric

        items = [Metric(k, float(v), ts, step) for k, v, step, ts in rows]
        for i in range(0, len(items), 1000):
            self.client.log_batch(run_id, metrics=items[i:i + 1000])

    def log_model_metrics(self, run_id: str, model_id: str, metrics: dict[str, float]) -> None:
        """Metrics attached to a LoggedModel (shown on the model's page), logged from the run that measured them."""
        for k, v in metrics.items():
            self.client.log_metric(run_id, k, float(v), step=0, model_id=model_id)

    def log_artifacts(self, run_id: str, local_dir: Path, artifact_path: str | None = None) -> None:
        self.client.log_artifacts(run_id, str(local_dir), artifact_path)

    # -- models --------------------------------------------------------------------------------------------------
    def register(self, name: str, files: Path, experiment: str, run_id: str | None, tags: dict[str, str],
                 params: dict[str, str], parent_model_ids: list[str], model_type: str) -> tuple[int, str, str]:
        """Files → READY LoggedModel → new version of registered model `name`. Returns (version, model_id, uri)."""
        from mlflow.entities import LoggedModelInput
        from mlflow.exceptions import MlflowException

        tags = {k: v for k, v in tags.items() if len(v) <= _TAG_LIMIT}
        client = self.client
        model = client.create_logged_model(self.experiment_id(experiment), name=name, source_run_id=run_id,
                                           tags=tags, params=params, model_type=model_type)
        try:
            client.log_model_artifacts(model.model_id, str(files))
        except BaseException:
            client.finalize_logged_model(model.model_id, "FAILED")
            raise
        client.finalize_logged_model(model.model_id, "READY")
        version = self.new_version(name, model.model_id, run_id, tags)
        if run_id and parent_model_ids:  # lineage mirror: the run consumed its parents' models
            client.log_inputs(run_id, models=[LoggedModelInput(m) for m in parent_model_ids])
        return version, model.model_id, client.get_logged_model(model.model_id).artifact_location

    def new_version(self, name: str, model_id: str, run_id: str | None, tags: dict[str, str]) -> int:
        """A version of registered model `name` for an existing LoggedModel (also one another name registered)."""
        from mlflow.exceptions import MlflowException

        client = self.client
        try:
            client.create_registered_model(name)
        except MlflowException as e:
            if "already exists" not in str(e):
                raise
        tags = {k: v for k, v in tags.items() if len(v) <= _TAG_LIMIT}
        mv = client.create_model_version(name, source=f"models:/{model_id}", run_id=run_id, tags=tags,
                                         model_id=model_id)
        return int(mv.version)

    def set_alias(self, name: str, alias: str, version: int) -> None:
        self.client.set_registered_model_alias(name, alias, str(version))

    def set_version_tags(self, name: str, version: int, tags: dict[str, str]) -> None:
        for k, v in tags.items():
            self.client.set_model_version_tag(name, str(version), k, v[:_TAG_LIMIT])

    def find_versions(self, filter_string: str) -> list:
        return list(self.client.search_model_versions(filter_string))

    def download(self, model_id: str, dst: Path) -> Path:
        import mlflow

        dst.mkdir(parents=True, exist_ok=True)
        return Path(mlflow.artifacts.download_artifacts(artifact_uri=f"models:/{model_id}", dst_path=str(dst)))
