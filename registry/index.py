"""Our own index of artifacts, aliases and lineage, in SQLite next to MLflow's database.

MLflow 3 has no parent→child link between model versions, and `import mlflow` costs 1–2 s, so the fast paths (cache
lookups of a fully cached pipeline, `registry list`, lineage) read this index only; every row is mirrored into MLflow
(model version tags, LoggedModelInput). Reads never create the file, so a failed load writes nothing.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

from registry.errors import StoreError, database_error
from registry.record import ArtifactRecord

_SCHEMA = """
create table if not exists artifacts (
    name text not null, version integer not null, kind text not null, content_key text not null,
    digest text not null, path text not null, terrains text, env_spec text, parents text, metrics text,
    metadata text, config text, stage_kind text, stage_id text, pipeline text, model_id text, run_id text,
    created real, primary key (name, version));
create index if not exists artifacts_key on artifacts (content_key);
create table if not exists aliases (
    name text not null, alias text not null, version integer not null, primary key (name, alias));
create table if not exists files (
    name text not null, version integer not null, manifest text not null, primary key (name, version));
"""
_JSON = ("terrains", "env_spec", "parents", "metrics", "metadata", "config")
_COLUMNS = ("name", "version", "kind", "content_key", "digest", "path", *_JSON, "stage_kind", "stage_id",
            "pipeline", "model_id", "run_id", "created")


def stored_path(home: Path, path: str) -> str:
    """A path under the store as written to the index: relative to `$PARKOUR_HOME`, so a moved store still works."""
    p = Path(path)
    return str(p.relative_to(home)) if p.is_absolute() and p.is_relative_to(home) else str(p)


def local_path(home: Path, stored: str) -> str:
    """The index's path made absolute under `home`. Rows written before paths were relative hold the old home's
    absolute path: if that is gone, the same tail under this home (`artifacts/…`, `cache/…`) is taken instead."""
    p = Path(stored)
    if not p.is_absolute():
        return str(home / p)
    if not p.exists():
        for i, part in enumerate(p.parts):
            if part in ("artifacts", "cache") and (home.joinpath(*p.parts[i:])).exists():
                return str(home.joinpath(*p.parts[i:]))
    return str(p)


def check_home(home: Path) -> None:
    """`home`, or the nearest part of its path that exists, is a directory."""
    existing = next(p for p in (home, *home.parents) if p.exists())
    if not existing.is_dir():
        raise StoreError(f"$PARKOUR_HOME {home} is not a directory" if existing == home else
                         f"$PARKOUR_HOME {home} is not usable: {existing} is not a directory")


class Index:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.home = self.path.parent

    def _connect(self, write: bool) -> sqlite3.Connection | None:
        check_home(self.home)  # reads would say "empty" where no store can ever be
        if not write and not self.path.exists():
            return None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            conn = sqlite3.connect(self.path, timeout=60.0)
            conn.row_factory = sqlite3.Row
            if write:
                conn.executescript(_SCHEMA)
        except sqlite3.DatabaseError as e:
            raise self._damaged(e) from None
        return conn

    def _damaged(self, e: Exception) -> StoreError:
        return database_error("the registry index", self.path, e, "rebuild it from MLflow with "
                              "`parkour registry rebuild-index`")

    def _query(self, sql: str, args: tuple = ()) -> list[sqlite3.Row]:
        conn = self._connect(write=False)
        if conn is None:
            return []
        try:
            return conn.execute(sql, args).fetchall()
        except sqlite3.OperationalError as e:  # index file exists but tables not yet created by the first writer
            if "no such table" in str(e):
                return []
            raise self._damaged(e) from None
        except sqlite3.DatabaseError as e:
            raise self._damaged(e) from None
        finally:
            conn.close()

    def _aliases(self, name: str, version: int) -> tuple[str, ...]:
        rows = self._query("select alias from aliases where name = ? and version = ? order by alias", (name, version))
        return tuple(r["alias"] for r in rows)

    def _record(self, row: sqlite3.Row) -> ArtifactRecord:
        data = {k: row[k] for k in _COLUMNS}
        for k in _JSON:
            data[k] = json.loads(data[k]) if data[k] else ({} if k in ("env_spec", "metrics", "metadata", "config")
                                                          else [])
        data["terrains"], data["parents"] = tuple(data["terrains"]), tuple(data["parents"])
        data["path"] = local_path(self.home, data["path"])
        return ArtifactRecord(**data, aliases=self._aliases(row["name"], row["version"]))

    # -- reads ---------------------------------------------------------------------------------------------------
    def get(self, name: str, version: int) -> ArtifactRecord | None:
        rows = self._query("select * from artifacts where name = ? and version = ?", (name, version))
        return self._record(rows[0]) if rows else None

    def find_key(self, content_key: str, name: str = "") -> ArtifactRecord | None:
        """The newest version made with this content key (a forced rerun adds a newer one), one named `name` first."""
        rows = self._query("select * from artifacts where content_key = ? order by (name = ?) desc, created desc "
                           "limit 1", (content_key, name))
        return self._record(rows[0]) if rows else None

    def latest_version(self, name: str) -> int | None:
        rows = self._query("select max(version) as v from artifacts where name = ?", (name,))
        return rows[0]["v"] if rows and rows[0]["v"] is not None else None

    def alias_version(self, name: str, alias: str) -> int | None:
        rows = self._query("select version from aliases where name = ? and alias = ?", (name, alias))
        return rows[0]["version"] if rows else None

    def list(self, kind: str | None = None, name: str | None = None) -> list[ArtifactRecord]:
        sql, args = "select * from artifacts where 1 = 1", []
        if kind:
            sql, args = sql + " and kind = ?", [*args, kind]
        if name:
            sql, args = sql + " and name = ?", [*args, name]
        return [self._record(r) for r in self._query(sql + " order by name, version", tuple(args))]

    def _execute(self, sql: str, args: tuple | list) -> None:
        conn = self._connect(write=True)
        try:
            with conn:
                conn.execute(sql, args)
        except sqlite3.DatabaseError as e:
            raise self._damaged(e) from None
        finally:
            conn.close()

    def manifest(self, name: str, version: int) -> dict[str, list[int]] | None:
        """Size and mtime of each file when registered (registry.contract.manifest); None for older rows."""
        rows = self._query("select manifest from files where name = ? and version = ?", (name, version))
        return json.loads(rows[0]["manifest"]) if rows else None

    # -- writes (callers hold the registry lock) -------------------------------------------------------------------
    def insert(self, rec: ArtifactRecord) -> None:
        values = []
        for k in _COLUMNS:
            v = getattr(rec, k)
            values.append(json.dumps(list(v) if isinstance(v, tuple) else v, sort_keys=True) if k in _JSON else v)
        values[_COLUMNS.index("path")] = stored_path(self.home, rec.path)
        self._execute(f"insert or replace into artifacts ({', '.join(_COLUMNS)}) values "
                      f"({', '.join('?' * len(_COLUMNS))})", values)

    def set_manifest(self, name: str, version: int, manifest: dict[str, list[int]]) -> None:
        self._execute("insert or replace into files (name, version, manifest) values (?, ?, ?)",
                      (name, version, json.dumps(manifest, sort_keys=True)))

    def set_alias(self, name: str, alias: str, version: int) -> None:
        self._execute("insert or replace into aliases (name, alias, version) values (?, ?, ?)",
                      (name, alias, version))

    def merge_metrics(self, name: str, version: int, metrics: dict[str, float]) -> None:
        rec = self.get(name, version)
        if rec is None:
            raise KeyError(f"{name}@v{version}")
        merged = {**rec.metrics, **{k: float(v) for k, v in metrics.items()}}
        self._execute("update artifacts set metrics = ? where name = ? and version = ?",
                      (json.dumps(merged, sort_keys=True), name, version))


