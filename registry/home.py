"""Where the artifact store lives: `$PARKOUR_HOME` (default `./.parkour/`) holds the MLflow SQLite database, the
artifact directory, our lineage index, locks and the stages' work directories.

MLflow 3 defaults to `sqlite:///<cwd>/mlflow.db` but puts artifacts in `<cwd>/mlruns`, so both are set explicitly.
`PARKOUR_TRACKING_URI` points tracking and registry at a shared MLflow server instead; the index, locks and work
directories stay local under `$PARKOUR_HOME`.
"""

from __future__ import annotations

import os
from pathlib import Path

from terrains.home import parkour_home  # noqa: F401 — one resolver for the whole project (terrains/home.py)


def tracking_uri(home: Path | None = None) -> str:
    return os.environ.get("PARKOUR_TRACKING_URI") or f"sqlite:///{(home or parkour_home()) / 'mlflow.db'}"


def is_embedded() -> bool:
    """True when MLflow runs on the SQLite store inside `$PARKOUR_HOME` (no shared server)."""
    return not os.environ.get("PARKOUR_TRACKING_URI")


def artifact_root(home: Path | None = None) -> Path:
    return (home or parkour_home()) / "artifacts"


def index_path(home: Path | None = None) -> Path:
    return (home or parkour_home()) / "index.db"


def work_root(home: Path | None = None) -> Path:
    return (home or parkour_home()) / "work"


def lock_root(home: Path | None = None) -> Path:
    return (home or parkour_home()) / "locks"
