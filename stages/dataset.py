"""The dataset artifact (kind `dataset`, written by the `record` stage, read by distill's behaviour cloning).

    dataset.json   the header: format version, sequence length, the groups and arrays (shape, dtype, scale), the
                   world's terrain names (what `terrain_id` indexes), the observation settings it was recorded with
                   (`stages.observation_settings`), and every shard's file, sequence count and sha256
    shard_NNNNN.npz  uncompressed numpy arrays, each (sequences, sequence_length, ...): one per observation group
                   (`obs.<group>`), `actions` (the teacher's noise-free labels, float32), `dones` (uint8: the episode
                   ended after this step, as the env's `step` returned it) and `terrain_id` (int16)

Depth is stored as uint8 metres x 255 / max_depth (header `scale`: metres per count, half a count of error, ~4 mm at
2 m) or as float16. Numpy only: the loader verifies each shard's checksum and names the file it refuses.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

HEADER_FILE = "dataset.json"
PROGRESS_FILE = "shards.json"  # a recording in progress: the shards complete so far
FORMAT, VERSION = "parkour-dataset", 1
LABELS = {"actions": "float32", "dones": "uint8", "terrain_id": "int16"}  # per step, beside the observation groups


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def group_spec(name: str, shape: tuple[int, ...], depth_dtype: str, max_depth: float) -> dict[str, Any]:
    """How one observation group is stored: depth compactly (uint8 with a scale, or float16), the rest float32."""
    if name != "depth":
        return {"shape": list(shape), "dtype": "float32"}
    if depth_dtype == "uint8":
        return {"shape": list(shape), "dtype": "uint8", "scale": max_depth / 255.0, "unit": "m"}
    return {"shape": list(shape), "dtype": "float16", "unit": "m"}


def encode(values: np.ndarray, spec: dict[str, Any]) -> np.ndarray:
    if spec["dtype"] == "uint8":
        return np.clip(np.rint(values / spec["scale"]), 0, 255).astype(np.uint8)
    return values.astype(spec["dtype"])


def decode(stored: np.ndarray, spec: dict[str, Any]) -> np.ndarray:
    """Stored values as float32 (depth in metres)."""
    out = stored.astype(np.float32)
    return out * np.float32(spec["scale"]) if spec["dtype"] == "uint8" else out


class DatasetWriter:
    """Writes sequences as shards and, on `close()`, the header. A shard holds whole `add` calls (at least
    `shard_sequences` sequences, the last one fewer) and is listed in `shards.json` once complete, so a crashed
    recording goes on after its last shard (`resume`)."""

    def __init__(self, out: Path, groups: dict[str, dict[str, Any]], sequence_length: int, shard_sequences: int,
                 meta: dict[str, Any]) -> None:
        self.out, self.groups, self.length, self.per_shard = Path(out), groups, sequence_length, shard_sequences
        self.meta, self.shards, self._pending = meta, [], []
        self.out.mkdir(parents=True, exist_ok=True)

    def resume(self) -> int:
        """Take up the complete shards a crashed writer left in `out`; the number of sequences they hold."""
        f = self.out / PROGRESS_FILE
        self.shards = []
        for shard in json.loads(f.read_text()) if f.is_file() else []:
            if not (self.out / shard["file"]).is_file() or _sha256(self.out / shard["file"]) != shard["sha256"]:
                break  # the shards after a damaged one are recorded again
            self.shards.append(shard)
        return sum(s["sequences"] for s in self.shards)

    def add(self, arrays: dict[str, np.ndarray]) -> None:
        """Sequences as float arrays `(S, L, ...)`: `obs.<group>` per group, `actions`, `dones`, `terrain_id`."""
        stored = {f"obs.{g}": encode(arrays[f"obs.{g}"], spec) for g, spec in self.groups.items()}
        stored.update({k: arrays[k].astype(dtype) for k, dtype in LABELS.items()})
        for k, v in stored.items():
            if v.shape[1] != self.length:
                raise ValueError(f"dataset writer: {k} has sequences of {v.shape[1]} steps, not {self.length}")
        self._pending.append(stored)
        if sum(len(p["actions"]) for p in self._pending) >= self.per_shard:
            self._flush()

    def _flush(self) -> None:
        if not self._pending:
            return
        name, tmp = f"shard_{len(self.shards):05d}.npz", self.out / "shard.tmp"
        with tmp.open("wb") as f:
            np.savez(f, **{k: np.concatenate([p[k] for p in self._pending]) for k in self._pending[0]})
        os.replace(tmp, self.out / name)  # a crash mid-write leaves no truncated shard
        self.shards.append({"file": name, "sequences": sum(len(p["actions"]) for p in self._pending),
                            "sha256": _sha256(self.out / name)})
        self._pending = []
        (self.out / "shards.tmp").write_text(json.dumps(self.shards))
        os.replace(self.out / "shards.tmp", self.out / PROGRESS_FILE)

    def close(self) -> dict[str, Any]:
        self._flush()
        header = {"format": FORMAT, "version": VERSION, "sequence_length": self.length,
                  "num_sequences": sum(s["sequences"] for s in self.shards), "groups": self.groups,
                  "labels": {k: {"dtype": v} for k, v in LABELS.items()}, **self.meta, "shards": self.shards}
        (self.out / HEADER_FILE).write_text(json.dumps(header, indent=1) + "\n")
        (self.out / PROGRESS_FILE).unlink(missing_ok=True)
        return header


@dataclass
class Dataset:
    """A loaded dataset: its header and every array `(S, L, ...)` as stored (depth still compact)."""

    path: Path
    header: dict[str, Any]
    arrays: dict[str, np.ndarray]

    @property
    def num_sequences(self) -> int:
        return int(self.header["num_sequences"])

    @property
    def sequence_length(self) -> int:
        return int(self.header["sequence_length"])

    @property
    def groups(self) -> dict[str, dict[str, Any]]:
        return self.header["groups"]

    def observations(self, group: str, index: np.ndarray | slice = slice(None)) -> np.ndarray:
        """One group's sequences decoded to float32, `(S, L, ...)`."""
        return decode(self.arrays[f"obs.{group}"][index], self.groups[group])


def read_header(path: Path, who: str) -> dict[str, Any]:
    f = Path(path) / HEADER_FILE
    try:
        header = json.loads(f.read_text())
    except OSError:
        raise ValueError(f"{who}: {f} is missing (not a dataset artifact)") from None
    except ValueError as e:
        raise ValueError(f"{who}: {f}: not JSON ({e})") from None
    if header.get("format") != FORMAT or header.get("version") != VERSION:
        raise ValueError(f"{who}: {f}: format {header.get('format')!r} version {header.get('version')!r}; "
                         f"this code reads {FORMAT!r} version {VERSION}")
    return header


def load_dataset(path: Path, who: str) -> Dataset:
    """Read and verify a dataset directory: each shard's checksum, arrays and shapes against the header."""
    path = Path(path)
    header = read_header(path, who)
    parts: dict[str, list[np.ndarray]] = {}
    for i, shard in enumerate(header["shards"]):
        f = path / shard["file"]
        if not f.is_file():
            raise ValueError(f"{who}: {f} is missing (shards[{i}] of {path / HEADER_FILE})")
        if _sha256(f) != shard["sha256"]:
            raise ValueError(f"{who}: {f} is damaged: its sha256 differs from shards[{i}].sha256 in {HEADER_FILE}")
        with np.load(f) as z:
            for k in z.files:
                parts.setdefault(k, []).append(z[k])
    arrays = {k: np.concatenate(v) for k, v in parts.items()}
    _check_arrays(path, header, arrays, who)
    return Dataset(path, header, arrays)


def _check_arrays(path: Path, header: dict[str, Any], arrays: dict[str, np.ndarray], who: str) -> None:
    s, length = header["num_sequences"], header["sequence_length"]
    expected = {f"obs.{g}": (tuple(spec["shape"]), spec["dtype"]) for g, spec in header["groups"].items()}
    expected.update({"actions": ((None,), "float32"), "dones": ((), "uint8"), "terrain_id": ((), "int16")})
    for name, (shape, dtype) in expected.items():
        a = arrays.get(name)
        if a is None:
            raise ValueError(f"{who}: {path}: the shards hold no array {name!r} ({HEADER_FILE} lists it)")
        tail = tuple(a.shape[2:]) if shape == (None,) else shape
        if a.shape != (s, length, *tail) or a.dtype != np.dtype(dtype):
            raise ValueError(f"{who}: {path}: array {name!r} is {a.dtype}{list(a.shape)}, {HEADER_FILE} says "
                             f"{dtype}{[s, length, *tail]}")
