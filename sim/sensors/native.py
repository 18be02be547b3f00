"""Small C kernels of the sensors, compiled on first use with the system C compiler (nothing is linked at install).

Each kernel is built into `$PARKOUR_CACHE` (default `~/.cache/parkour`) under the hash of its source, the flags and
the machine type, built aside and then moved, so concurrent workers and an interrupted build never load a
half-written file. Callers fall back to their numpy / embreex path when `build` raises (no compiler) or the kernel is switched off.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path


def cache_dir() -> Path:
    return Path(os.environ.get("PARKOUR_CACHE") or Path.home() / ".cache" / "parkour")


FLAGS = ("-O3", "-fno-math-errno", "-shared", "-fPIC")  # -O3: gcc vectorizes the image loops only there


def _compile(source: Path, out: Path) -> None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler (cc / gcc) on PATH")
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
        built = Path(tmp) / out.name
        subprocess.run([cc, *FLAGS, str(source), "-o", str(built), "-lm"], check=True,
                       capture_output=True, timeout=120)
        os.replace(built, out)


def build(source: Path) -> ctypes.CDLL:
    """The compiled kernel of `source` (a .c file), built now if this machine has not built this source before."""
    digest = hashlib.sha256(source.read_bytes() + " ".join(FLAGS).encode()).hexdigest()[:16]
    so = cache_dir() / f"{source.stem}-{platform.machine()}-{digest}.so"
    if not so.exists():
        _compile(source, so)
    return ctypes.CDLL(str(so))


def failure(e: Exception) -> str:
    """A build or load failure in one line (a compiler's stderr, shortened)."""
    return e.stderr.decode(errors="replace").strip()[:200] if isinstance(e, subprocess.CalledProcessError) else str(e)
