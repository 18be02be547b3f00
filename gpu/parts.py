"""The carried pack: one tar.xz stream of installed packages, cut into parts that travel in separate device calls,
with a manifest of checksums. Standard library only: this module also runs on the GPU machine, which has no index.

Layout: `.gpu/a/{manifest.json, pack.a}` and `.gpu/b/{manifest.json, pack.b}`; the same manifest
rides with each part so that the device can tell a stale part A (from another pack) from the right one.
"""

from __future__ import annotations

import hashlib
import io
import json
import lzma
import os
import tarfile
from pathlib import Path

MANIFEST = "manifest.json"
MIB = 1 << 20
CALL_LIMIT = 64 * MIB  # what one device call may carry, the working tree included
PART_NAMES = ("a", "b")


class PartError(Exception):
    """A part missing, damaged or from another pack: the message names the part and what to do."""


def sha256_file(path: Path, chunk: int = 4 * MIB) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def part_dir(root: Path, name: str) -> Path:
    return Path(root) / name


def part_file(root: Path, name: str) -> Path:
    return part_dir(root, name) / f"pack.{name}"


def load_manifest(root: Path, name: str) -> dict:
    path = part_dir(root, name) / MANIFEST
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise PartError(f"part {name}: {path} is missing") from None
    except (OSError, ValueError) as e:
        raise PartError(f"part {name}: {path} is unreadable ({e})") from None


def verify_part(root: Path, name: str, manifest: dict | None = None) -> dict:
    """The part's manifest entry, after checking its file's size and sha256 against the manifest."""
    manifest = manifest or load_manifest(root, name)
    entry = next((p for p in manifest["parts"] if p["name"] == name), None)
    if entry is None:
        raise PartError(f"part {name}: not in the manifest of pack {manifest.get('pack')}")
    path = part_file(root, name)
    if not path.is_file():
        raise PartError(f"part {name}: {path} is missing")
    if path.stat().st_size != entry["bytes"]:
        raise PartError(f"part {name}: {path} holds {path.stat().st_size} bytes, the manifest says {entry['bytes']}")
    if sha256_file(path) != entry["sha256"]:
        raise PartError(f"part {name}: {path} fails its sha256 check (damaged or from another pack)")
    return entry


def verify_all(root: Path) -> dict:
    """Every part present, of one pack, each with its checksum: the manifest."""
    manifests = [load_manifest(root, n) for n in PART_NAMES]
    for name, m in zip(PART_NAMES[1:], manifests[1:]):
        if m["pack"] != manifests[0]["pack"]:
            raise PartError(f"part {name}: from pack {m['pack']}, part a from pack {manifests[0]['pack']}; "
                            "run `make gpu-pack` again")
    for name in PART_NAMES:
        verify_part(root, name, manifests[0])
    return manifests[0]


class _Joined(io.RawIOBase):
    """The parts read back to back as one stream, hashed on the way (the whole stream's sha256 is in the manifest)."""

    def __init__(self, paths: list[Path]):
        self._files = [open(p, "rb") for p in paths]
        self._i = 0
        self.sha = hashlib.sha256()

    def readable(self) -> bool:
        return True

    def readinto(self, buf) -> int:
        while self._i < len(self._files):
            n = self._files[self._i].readinto(buf)
            if n:
                self.sha.update(memoryview(buf)[:n])
                return n
            self._files[self._i].close()
            self._i += 1
        return 0


def install(root: Path, target: Path) -> dict:
    """Verify the parts, then extract the joined stream into `target` (once per pack: a marker file says it is done).
    Returns the manifest."""
    manifest = verify_all(root)
    marker = Path(target) / f".installed-{manifest['pack']}"
    if marker.is_file():
        return manifest
    Path(target).mkdir(parents=True, exist_ok=True)
    joined = _Joined([part_file(root, n) for n in PART_NAMES])
    with lzma.open(io.BufferedReader(joined, 4 * MIB)) as xz, tarfile.open(fileobj=xz, mode="r|") as tar:
        kwargs = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
        tar.extractall(target, **kwargs)
        while xz.read(MIB):  # the tar's end padding and the stream's footer: so that the whole stream is hashed
            pass
    if joined.sha.hexdigest() != manifest["stream"]["sha256"]:
        raise PartError(f"pack {manifest['pack']}: the joined parts fail the stream's sha256; "
                        "run `make gpu-pack` again")
    marker.write_text(json.dumps(manifest["packages"]))
    return manifest


def write_parts(stream: Path, root: Path, info: dict, cut: int | None = None) -> dict:
    """Cut the compressed `stream` into parts a and b (at `cut` bytes, default the middle), write each part's folder
    with the manifest; return the manifest."""
    size = stream.stat().st_size
    cut = size // 2 if cut is None else cut
    stream_sha = sha256_file(stream)
    parts = []
    with open(stream, "rb") as src:
        for name, n in zip(PART_NAMES, (cut, size - cut)):
            part_dir(root, name).mkdir(parents=True, exist_ok=True)
            path = part_file(root, name)
            with open(path, "wb") as dst:
                left = n
                while left:
                    block = src.read(min(left, 4 * MIB))
                    dst.write(block)
                    left -= len(block)
            parts.append({"name": name, "file": path.name, "bytes": n, "sha256": sha256_file(path)})
    manifest = {**info, "pack": stream_sha[:16], "stream": {"bytes": size, "sha256": stream_sha}, "parts": parts}
    for name in PART_NAMES:
        (part_dir(root, name) / MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True))
    return manifest


def folder_bytes(path: Path) -> int:
    """Bytes of the regular files under `path` (a file counts itself)."""
    path = Path(path)
    if path.is_file():
        return path.stat().st_size
    return sum(os.path.getsize(os.path.join(d, f)) for d, _, files in os.walk(path) for f in files
               if not os.path.islink(os.path.join(d, f)))
