"""`parkour registry pack REF DIR`: an artifact's files plus `lineage.json`, ready to commit or to copy to another
machine, where a pipeline's `import` stage (stages/imported.py) registers it again with its history.

lineage.json lists the artifact's record, then every ancestor's (breadth first): ref, kind, content key, digest,
stage, pipeline, config, metrics and parents. An ancestor that was itself imported brings the records of its own
lineage.json, so the chain reaches the runs that trained it.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from registry.contract import LINEAGE_FILE, POLICY_FILE, display_path, read_lineage, write_lineage
from registry.contract import POLICY_ARTIFACT_KINDS as POLICY_KINDS
from registry.record import ArtifactRecord


def lineage_record(rec: ArtifactRecord) -> dict[str, Any]:
    imported = rec.metadata.get("imported_from")
    return {"ref": rec.ref, "name": rec.name, "version": rec.version, "kind": rec.kind,
            "content_key": rec.content_key, "digest": rec.digest, "stage_kind": rec.stage_kind,
            "stage_id": rec.stage_id, "pipeline": rec.pipeline, "terrains": list(rec.terrains),
            "parents": list(rec.parents), "metrics": dict(rec.metrics), "config": rec.config,
            "imported_from": display_path(imported) if imported else "",
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(rec.created))}


def lineage_records(registry, rec: ArtifactRecord) -> list[dict[str, Any]]:
    out, seen, queue = [], set(), [rec]

    def add(record: dict[str, Any]) -> None:
        key = (record.get("ref"), record.get("content_key"))
        if key not in seen:
            seen.add(key)
            out.append(record)

    while queue:
        r = queue.pop(0)
        if (r.ref, r.content_key) in seen:
            continue
        add(lineage_record(r))
        for earlier in read_lineage(Path(r.path)):  # an imported artifact: the history it came with
            add(earlier)
        queue.extend(registry.resolve(p) for p in r.parents)
    return out


POLICY_ONLY_KEYS = ("actor_state_dict", "student_state_dict", "infos", "iter")


def strip_to_policy(src: Path, dst: Path) -> None:
    """The checkpoint without what only training needs (critic, optimizer, a distillation's teachers): enough to
    evaluate, export, fine-tune from or distill with, not to resume."""
    import torch

    ckpt = torch.load(src, map_location="cpu", weights_only=False)
    torch.save({k: ckpt[k] for k in POLICY_ONLY_KEYS if k in ckpt}, dst)


def pack(registry, ref: str, out: Path, policy_only: bool = False) -> Path:
    """Write `ref`'s files and lineage.json to `out` (a new directory, or one `pack` wrote before, replaced whole);
    `policy_only` strips policy.pt to the policy (strip_to_policy)."""
    rec = registry.verified(registry.resolve(ref), full=True)  # never ship a damaged artifact
    if rec.kind not in POLICY_KINDS:
        raise ValueError(f"{rec.ref} is a {rec.kind} artifact; only policies ({', '.join(POLICY_KINDS)}) are packed")
    out = Path(out)
    if out.exists() and not (out / LINEAGE_FILE).is_file():
        raise ValueError(f"{out} exists and was not written by `registry pack`; choose a new directory")
    records = lineage_records(registry, rec)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    tmp.chmod(0o755)  # mkdtemp makes it private; a packed checkpoint is meant to be shared
    try:  # nothing half-written: build next to the target, then swap it in
        for f in Path(rec.path).iterdir():
            if f.is_file() and f.name != LINEAGE_FILE:
                if policy_only and f.name == POLICY_FILE:
                    strip_to_policy(f, tmp / f.name)
                else:
                    shutil.copy2(f, tmp / f.name)
        records[0]["packed"] = "policy only" if policy_only else "whole"
        write_lineage(tmp, records)
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out
