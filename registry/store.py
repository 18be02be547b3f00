"""The artifact registry: our index for lineage and fast lookups, MLflow 3 as the mirror users browse.

A version becomes visible only when complete: files → READY LoggedModel → model version → index row, all under the
registry lock; cache lookups read the index, so a crash anywhere before the last step leaves nothing a consumer sees.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from registry.contract import damage as files_damage
from registry.contract import manifest
from registry.errors import DamagedArtifact, RegistryError, StoreError, database_error
from registry.home import artifact_root, index_path, is_embedded, lock_root, parkour_home, tracking_uri
from registry.index import Index, check_home
from registry.locks import FileLock
from registry.mirror import MlflowMirror, flatten_params, local_path
from registry.record import ArtifactRecord
from registry.refs import LATEST, Ref, check_alias, parse_ref

__all__ = ["DamagedArtifact", "Registry", "RegistryError", "StoreError"]


_GROUP_KEYS = ("group", "seed", "group_seeds", "point", "stage")  # another group's membership is not copied


def _group_tags(group: dict[str, Any] | None) -> dict[str, str]:
    return {"group": str(group["group"]), "seed": str(group.get("seed"))} if group else {}




class Registry:
    def __init__(self, home: Path | None = None):
        self.home = Path(home).expanduser().resolve() if home else parkour_home()
        self.index = Index(index_path(self.home))
        self.lock = FileLock(lock_root(self.home) / "registry.lock")
        self._mirror: MlflowMirror | None = None

    @property
    def tracking_uri(self) -> str:
        return tracking_uri(self.home)

    @property
    def mirror(self) -> MlflowMirror:
        if self._mirror is None:
            self._mirror = MlflowMirror(self.tracking_uri, artifact_root(self.home) if is_embedded() else None,
                                        self.lock)
        return self._mirror

    @contextmanager
    def writing(self) -> Iterator[MlflowMirror]:
        """Hold the single-writer lock for MLflow and the index (across processes). A damaged MLflow database, a
        read-only store or a full disk becomes one StoreError line."""
        self.check_usable()
        try:
            with self.lock:
                yield self.mirror
        except StoreError:
            raise
        except OSError as e:
            raise StoreError(f"writing the store {self.home} failed: {e.filename or ''} {e.strerror or e}".strip()
                             ) from None
        except Exception as e:
            chain = [e]
            while chain[-1].__cause__ is not None and len(chain) < 8:
                chain.append(chain[-1].__cause__)
            text = " ".join(str(x) for x in chain)
            if "disk is full" in text or "No space left" in text:
                raise StoreError(f"the disk holding {self.home} is full (writing MLflow's database); free space and "
                                 f"run again: registered artifacts are kept, stages resume from their checkpoints"
                                 ) from None
            if is_embedded() and any(type(x).__name__ in ("DatabaseError", "OperationalError") for x in chain):
                raise database_error("the MLflow database", self.home / "mlflow.db", chain[-1],
                                     "restore it from a backup (index.db and artifacts/ are intact; a new "
                                     "database would reuse version numbers the index already holds)") from None
            raise

    def check_usable(self) -> None:
        """`$PARKOUR_HOME` is (or can be made) a directory this process can write: said once, up front."""
        check_home(self.home)
        try:
            self.home.mkdir(parents=True, exist_ok=True)
            probe = self.home / f".write-probe.{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as e:
            raise StoreError(f"$PARKOUR_HOME {self.home} is not usable: {e.strerror or e}") from None

    # -- reads ---------------------------------------------------------------------------------------------------
    def _with_latest(self, rec: ArtifactRecord) -> ArtifactRecord:
        if self.index.latest_version(rec.name) == rec.version and LATEST not in rec.aliases:
            rec.aliases = (*rec.aliases, LATEST)
        return rec

    def find(self, content_key: str, search_mirror: bool = False, name: str = "") -> ArtifactRecord | None:
        """The newest READY artifact made with this content key, or None; one registered as `name` if there is one.
        The index answers; MLflow is asked too on a shared server, or with `search_mirror` (the driver does before
        training: a version registered just before a crash, ahead of its index row, is adopted instead of trained
        again)."""
        rec = self.index.find_key(content_key, name)
        if rec is None and (search_mirror or not is_embedded()):
            rec = self._adopt(f"tags.content_key = '{content_key}'")
        return self._with_latest(rec) if rec else None

    def resolve(self, ref: str | Ref) -> ArtifactRecord:
        r = parse_ref(ref, allow_bare=True) if isinstance(ref, str) else ref
        version = r.version
        if version is None:
            version = self.index.latest_version(r.name) if r.alias == LATEST else self.index.alias_version(r.name,
                                                                                                            r.alias)
        rec = self.index.get(r.name, version) if version is not None else None
        if rec is None and not is_embedded():
            rec = self._adopt_ref(r)
        if rec is None:
            known = sorted({x.name for x in self.index.list()})
            more = f" (+{len(known) - 12} more)" if len(known) > 12 else ""
            hint = f"; known names: {', '.join(known[:12])}{more}" if known else "; the registry is empty"
            raise RegistryError(f"no artifact {r}{hint}")
        return self._with_latest(rec)

    def damage(self, rec: ArtifactRecord, full: bool = False, pipeline_file: str = "") -> str:
        """"" when `rec`'s files are intact, else one line naming the artifact, what is wrong and how to rebuild it.
        Cheap by default (sizes and modification times against those registered; hashed only when they differ);
        `full` always hashes (before pack and export, which ship the files)."""
        problem = files_damage(Path(rec.path), rec.digest, self.index.manifest(rec.name, rec.version), full)
        if not problem:
            return ""
        where = pipeline_file or f"<the {rec.pipeline or 'its'} pipeline>"
        how = (f"rebuild it with `parkour pipeline run {where} --force {rec.stage_id}`" if rec.stage_id
               else "register it again")
        return f"artifact {rec.ref} is damaged: {problem}; {how}"

    def verified(self, rec: ArtifactRecord, full: bool = False) -> ArtifactRecord:
        problem = self.damage(rec, full)
        if problem:
            raise DamagedArtifact(problem)
        return rec

    def list(self, kind: str | None = None, name: str | None = None) -> list[ArtifactRecord]:
        return [self._with_latest(r) for r in self.index.list(kind=kind, name=name)]

    def lineage(self, ref: str | Ref) -> dict[str, Any]:
        """The tree of artifacts `ref` was made from, down to the experts (nodes carry kind)."""
        def node(rec: ArtifactRecord, path: tuple[str, ...]) -> dict[str, Any]:
            children = []
            for p in rec.parents:
                if p in path:  # cannot happen for registered data, but never loop
                    continue
                try:
                    children.append(node(self.resolve(p), (*path, p)))
                except RegistryError:
                    children.append({"ref": p, "name": p.split("@")[0], "kind": "missing", "parents": []})
            return {"ref": rec.ref, "name": rec.name, "version": rec.version, "kind": rec.kind,
                    "terrains": list(rec.terrains), "content_key": rec.content_key, "parents": children}

        rec = self.resolve(ref)
        return node(rec, (rec.ref,))

    # -- writes --------------------------------------------------------------------------------------------------
    def register(self, *, name: str, output: Any, content_key: str, digest: str,
                 parents: list[ArtifactRecord], config: dict[str, Any], stage_kind: str, stage_id: str = "",
                 pipeline: str = "standalone", run_id: str | None = None,
                 group: dict[str, Any] | None = None) -> ArtifactRecord:
        """Register a finished stage output (a `stages.base.StageOutput`: kind, path, terrains, env_spec, metrics,
        metadata) as a new version of `name` (the files are copied into the store). `group`: a replicate's group,
        seed and sweep point, kept in its metadata and as MLflow tags (`group`, `seed`)."""
        files = Path(output.path)
        if not files.is_dir() or not any(files.iterdir()):
            raise RegistryError(f"stage output {files} is missing or empty; nothing registered")
        parent_refs = [p.ref for p in parents]
        tags = {"kind": output.kind, "stage_kind": stage_kind, "stage_id": stage_id, "pipeline": pipeline,
                "content_key": content_key, "digest": digest, "terrains": json.dumps(list(output.terrains)),
                "parents": json.dumps(parent_refs), "env_spec": json.dumps(output.env_spec, sort_keys=True),
                **_group_tags(group)}
        with self.writing() as mirror:
            version, model_id, uri = mirror.register(
                name, files, experiment=pipeline, run_id=run_id, tags=tags, params=flatten_params(config),
                parent_model_ids=[p.model_id for p in parents if p.model_id], model_type=output.kind)
            if run_id and output.metrics:
                mirror.log_model_metrics(run_id, model_id, output.metrics)
            path = local_path(uri)
            if path is None or not path.is_dir():  # a shared server's store: keep a local copy to train from
                path = self.home / "cache" / name / f"v{version}"
                shutil.copytree(files, path, dirs_exist_ok=True)
            stored = manifest(path)
            if {k: v[0] for k, v in stored.items()} != {k: v[0] for k, v in manifest(files).items()}:
                raise RegistryError(f"the store's copy of {name} v{version} ({path}) differs from the stage's "
                                    f"files in {files} (disk full?); not registered")
            self.index.set_manifest(name, version, stored)
            rec = ArtifactRecord(name=name, version=version, kind=output.kind, content_key=content_key, digest=digest,
                                 path=str(path), terrains=tuple(output.terrains), env_spec=dict(output.env_spec),
                                 parents=tuple(parent_refs), metrics=dict(output.metrics),
                                 metadata={**output.metadata, **(group or {})}, config=config, stage_kind=stage_kind,
                                 stage_id=stage_id, pipeline=pipeline, model_id=model_id, run_id=run_id or "",
                                 created=time.time())
            self.index.insert(rec)
        return self._with_latest(rec)

    def link(self, rec: ArtifactRecord, *, name: str, parents: list[ArtifactRecord], stage_id: str,
             pipeline: str, group: dict[str, Any] | None = None) -> ArtifactRecord:
        """Register `rec`'s artifact (same files, same MLflow LoggedModel) as a new version of `name` too: two
        pipelines whose stages have the same content key share one artifact, and each finds it under its own name
        (design: name_prefix)."""
        tags = {"kind": rec.kind, "stage_kind": rec.stage_kind, "stage_id": stage_id, "pipeline": pipeline,
                "content_key": rec.content_key, "digest": rec.digest, "same_as": rec.ref,
                "terrains": json.dumps(list(rec.terrains)), "parents": json.dumps([p.ref for p in parents]),
                "env_spec": json.dumps(rec.env_spec, sort_keys=True), **_group_tags(group)}
        with self.writing() as mirror:
            version = mirror.new_version(name, rec.model_id, None, tags) if rec.model_id else \
                (self.index.latest_version(name) or 0) + 1
            new = ArtifactRecord(name=name, version=version, kind=rec.kind, content_key=rec.content_key,
                                 digest=rec.digest, path=rec.path, terrains=rec.terrains, env_spec=dict(rec.env_spec),
                                 parents=tuple(p.ref for p in parents), metrics=dict(rec.metrics),
                                 metadata={**{k: v for k, v in rec.metadata.items() if k not in _GROUP_KEYS},
                                           "same_as": rec.ref, **(group or {})},
                                 config=dict(rec.config),
                                 stage_kind=rec.stage_kind, stage_id=stage_id, pipeline=pipeline,
                                 model_id=rec.model_id, run_id=rec.run_id, created=time.time())
            files = self.index.manifest(rec.name, rec.version)
            if files is not None:
                self.index.set_manifest(name, version, files)
            self.index.insert(new)
        return self._with_latest(new)

    def promote(self, ref: str | Ref, alias: str) -> ArtifactRecord:
        check_alias(alias)
        rec = self.resolve(ref)
        with self.writing() as mirror:
            mirror.set_alias(rec.name, alias, rec.version)
            self.index.set_alias(rec.name, alias, rec.version)
        return self.resolve(f"{rec.name}@v{rec.version}")

    def attach_metrics(self, ref: str | Ref, metrics: dict[str, float], run_id: str | None = None) -> None:
        """Record metrics measured elsewhere (e.g. success rates from an evaluation) on an existing version."""
        rec = self.resolve(ref)
        with self.writing() as mirror:
            if run_id and rec.model_id:
                mirror.log_model_metrics(run_id, rec.model_id, metrics)
            else:
                mirror.set_version_tags(rec.name, rec.version, {f"metric.{k}": str(v) for k, v in metrics.items()})
            self.index.merge_metrics(rec.name, rec.version, metrics)

    # -- a shared MLflow server: versions another machine registered ----------------------------------------------
    def _adopt_ref(self, r: Ref) -> ArtifactRecord | None:
        if r.version is not None:
            return self._adopt(f"name = '{r.name}'", version=r.version)
        if r.alias == LATEST:
            return self._adopt(f"name = '{r.name}'")
        try:
            mv = self.mirror.client.get_model_version_by_alias(r.name, r.alias)
        except Exception:  # noqa: BLE001 — MLflow raises its own RESOURCE_DOES_NOT_EXIST
            return None
        return self._adopt(f"name = '{r.name}'", version=int(mv.version))

    def rebuild_index(self) -> tuple[int, list[str]]:
        """A new index from MLflow's model versions (the old file, if any, kept beside it as index.db.damaged-N):
        returns (versions adopted, refs skipped because their files are damaged). What only the index held — the
        per-version metadata (thread count, where an import came from) — is not in MLflow and stays empty."""
        with self.writing() as mirror:
            versions = [mv for mv in mirror.find_versions("") if "content_key" in mv.tags]
            if self.index.path.exists():
                os.replace(self.index.path, self.index.path.with_name(f"index.db.damaged-{int(time.time())}"))
            adopted, skipped = 0, []
            for mv in sorted(versions, key=lambda m: (m.creation_timestamp, m.name, int(m.version))):
                if self._adopt_version(mv) is None:
                    skipped.append(f"{mv.name}@v{mv.version}")
                else:
                    adopted += 1
        return adopted, skipped

    def _adopt(self, filter_string: str, version: int | None = None) -> ArtifactRecord | None:
        versions = [mv for mv in self.mirror.find_versions(filter_string)
                    if "content_key" in mv.tags and (version is None or int(mv.version) == version)]
        if not versions:
            return None
        return self._adopt_version(max(versions, key=lambda m: int(m.version)))

    def _adopt_version(self, mv) -> ArtifactRecord | None:
        t = mv.tags
        model_id = mv.source.removeprefix("models:/")
        model = self.mirror.client.get_logged_model(model_id)
        path = local_path(model.artifact_location)
        if path is None or not path.is_dir():
            path = self.mirror.download(model_id, self.home / "cache" / mv.name / f"v{mv.version}")
        rec = ArtifactRecord(name=mv.name, version=int(mv.version), kind=t["kind"], content_key=t["content_key"],
                             digest=t.get("digest", ""), path=str(path), terrains=tuple(json.loads(t.get("terrains",
                             "[]"))), env_spec=json.loads(t.get("env_spec", "{}")),
                             parents=tuple(json.loads(t.get("parents", "[]"))), stage_kind=t.get("stage_kind", ""),
                             stage_id=t.get("stage_id", ""), pipeline=t.get("pipeline", ""), model_id=model_id,
                             run_id=mv.run_id or "", created=mv.creation_timestamp / 1000.0,
                             metrics={m.key: m.value for m in model.metrics or []},
                             metadata={"same_as": t["same_as"]} if "same_as" in t else {})
        if files_damage(Path(path), rec.digest, None, full=True):  # e.g. registered, then cut short by a full disk
            return None
        with self.writing():
            self.index.set_manifest(rec.name, rec.version, manifest(Path(path)))
            self.index.insert(rec)
            for alias in mv.aliases:
                self.index.set_alias(mv.name, alias, rec.version)
        return self.index.get(rec.name, rec.version)
