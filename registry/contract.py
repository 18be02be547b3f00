"""The artifact contract: what an artifact directory holds, how its identity is computed and checked, and the pack
format (`lineage.json`). Stages write artifacts to it, the registry stores and verifies them against it, `registry pack`
and the `import` stage write and read its lineage file; none of it imports torch, a stage or the orchestrator.

    policy.pt     rsl_rl checkpoint; infos["policy"] = stages.models_io.policy_infos(...), infos["curves"]
    curves.csv    one row per training iteration (loss, steps/s, success per terrain)
    config.json   the stage config and the rsl_rl runner config it produced
    lineage.json  only in a packed directory: the artifact's record, then every ancestor's (breadth first)

An artifact's identity (`dir_digest`) covers what determines its behaviour: wall-clock figures (steps/s, seconds) and
the lineage history are left out, so a bit-identical rerun on a faster machine keeps every descendant cached.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

ARTIFACT_KINDS = ("expert", "foundation", "finetuned", "evaluation", "hierarchical", "vae", "dataset")
# the ones holding a policy.pt (a dataset holds recorded roll-outs: dataset.json and .npz shards, stages/dataset.py)
POLICY_ARTIFACT_KINDS = tuple(k for k in ARTIFACT_KINDS if k not in ("evaluation", "dataset"))
STUDENT_KINDS = ("foundation", "finetuned")  # artifact kinds that hold a student
# Which artifact kind each stage kind registers and each of its inputs accepts is declared on the kind
# (stages.base.StageConfig.INPUTS / OUTPUT): the registry stores artifacts and knows no stage kind.
POLICY_FILE, CURVES_FILE, CONFIG_FILE, LINEAGE_FILE = "policy.pt", "curves.csv", "config.json", "lineage.json"
NOT_IDENTITY = (LINEAGE_FILE,)  # history: re-packing with later metrics is the same artifact
_CLOCK_NAMES = {"seconds", "elapsed_s", "wall_s", "time_s", "started", "ended"}
_TORCH_SKIP = (".data/serialization_id",)


def is_wall_clock(name: Any) -> bool:
    """A curve column or record field that measures the machine, not the policy."""
    return isinstance(name, str) and (name.endswith("_per_s") or name in _CLOCK_NAMES)


# -- identity ----------------------------------------------------------------------------------------------------------
class _Opaque(dict):
    """Whatever class a checkpoint's pickle names, rebuilt as plain data (so torch need not be imported)."""

    def __init__(self, *args, **kwargs):
        super().__init__()
        self["__args__"] = list(args)

    def __setstate__(self, state):
        self["__state__"] = state

    def append(self, v):
        self.setdefault("__items__", []).append(v)

    def extend(self, vs):
        self.setdefault("__items__", []).extend(vs)


class _Unpickler(pickle.Unpickler):
    _types: dict[str, type] = {}

    def find_class(self, module: str, name: str):
        key = f"{module}.{name}"
        if key not in self._types:
            self._types[key] = type(key, (_Opaque,), {})
        return self._types[key]

    def persistent_load(self, pid):
        return ["storage", *[p if isinstance(p, (str, int)) else type(p).__name__ for p in pid]]


def _strip(obj: Any) -> Any:
    """`obj` without wall-clock entries, in place (the unpickled copy is ours)."""
    if isinstance(obj, dict):
        for k in [k for k in obj if is_wall_clock(k)]:
            del obj[k]
        for v in obj.values():
            if isinstance(v, (dict, list, tuple)):
                _strip(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            if isinstance(v, (dict, list, tuple)):
                _strip(v)
    return obj


def _torch_digest(f: Path, h) -> bool:
    """A torch zip checkpoint: its pickle minus wall-clock fields, then its tensor storages. False if not one."""
    try:
        z = zipfile.ZipFile(f)
    except zipfile.BadZipFile:
        return False
    with z:
        names = z.namelist()
        pkl = [n for n in names if n.endswith("/data.pkl")]
        if len(pkl) != 1:
            return False
        root = pkl[0][: -len("data.pkl")]
        h.update(repr(_strip(_Unpickler(io.BytesIO(z.read(pkl[0]))).load())).encode())
        for n in sorted(names):
            rel = n[len(root):]
            if n != pkl[0] and n.startswith(root) and rel not in _TORCH_SKIP:
                h.update(f"\0{rel}\0".encode())
                h.update(z.read(n))
    return True


def _curves_digest(f: Path, h) -> None:
    with f.open(newline="") as fh:
        rows = csv.reader(fh)
        header = next(rows, [])
        keep = [i for i, name in enumerate(header) if not is_wall_clock(name)]
        for row in [header, *rows]:
            h.update("\x1f".join(row[i] if i < len(row) else "" for i in keep).encode() + b"\n")


def _bytes(f: Path, h) -> None:
    with f.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)


def _files(path: Path) -> list[Path]:
    return sorted(p for p in Path(path).rglob("*") if p.is_file())


def dir_digest(path: Path) -> str:
    """An artifact's identity: its files (relative names and contents) without wall-clock figures or history."""
    h = hashlib.sha256()
    path = Path(path)
    for f in _files(path):
        rel = f.relative_to(path)
        if str(rel) in NOT_IDENTITY:
            continue
        h.update(f"{rel}\0".encode())
        if f.suffix == ".pt" and _torch_digest(f, h):
            pass
        elif f.name == CURVES_FILE:
            _curves_digest(f, h)
        else:
            _bytes(f, h)
        h.update(b"\0")
    return h.hexdigest()


def bytes_digest(path: Path) -> str:
    """Every file's bytes: the identity artifacts were registered with before `dir_digest` left timings out."""
    h = hashlib.sha256()
    path = Path(path)
    for f in _files(path):
        h.update(f"{f.relative_to(path)}\0".encode())
        _bytes(f, h)
        h.update(b"\0")
    return h.hexdigest()


# -- verification ------------------------------------------------------------------------------------------------------
def manifest(path: Path) -> dict[str, list[int]]:
    """Relative name -> [size, mtime_ns] of every file: the cheap check (`damage`) compares against it."""
    path = Path(path)
    out = {}
    for f in _files(path):
        st = f.stat()
        out[str(f.relative_to(path))] = [st.st_size, st.st_mtime_ns]
    return out


def damage(path: Path, digest: str, recorded: dict[str, list[int]] | None, full: bool = False) -> str:
    """"" when the files at `path` are the artifact `digest` names, else what is wrong (one line). Without `full`,
    files whose sizes and modification times match `recorded` are trusted; anything else is hashed."""
    path = Path(path)
    if not path.is_dir():
        return f"its directory {path} is missing"
    now = manifest(path)
    if recorded is not None:
        gone = sorted(set(recorded) - set(now))
        if gone:
            return f"{path / gone[0]} is missing"
        for name, (size, _) in recorded.items():
            if now[name][0] != size:
                return f"{path / name} has {now[name][0]} bytes, {size} when registered"
        if not full and now == recorded:
            return ""
    if not now:
        return f"its directory {path} is empty"
    if dir_digest(path) == digest or bytes_digest(path) == digest:
        return ""
    return f"the files in {path} do not match its digest {digest[:12]}"


# -- the pack format ---------------------------------------------------------------------------------------------------
def read_lineage(path: Path) -> list[dict[str, Any]]:
    """The packed artifact's record first, then its ancestors; [] when the directory has no lineage.json."""
    f = Path(path) / LINEAGE_FILE
    if not f.is_file():
        return []
    try:
        data = json.loads(f.read_text())
    except ValueError as e:
        raise ValueError(f"{f}: not JSON ({e})") from None
    if not isinstance(data, list) or not all(isinstance(r, dict) for r in data):
        raise ValueError(f"{f}: expected a list of artifact records")
    return data


def write_lineage(path: Path, records: list[dict[str, Any]]) -> None:
    (Path(path) / LINEAGE_FILE).write_text(json.dumps(records, indent=1, default=str) + "\n")


def display_path(path: str | Path) -> str:
    """Relative to the working directory when under it: records (and committed lineage files) hold no machine paths."""
    p = Path(path)
    return os.path.relpath(p) if p.is_absolute() and p.is_relative_to(Path.cwd()) else str(p)
