"""Shared fixtures."""

from __future__ import annotations

import pytest

import sim  # noqa: F401  (sim/__init__ picks EGL before any test module imports mujoco: tests/test_video.py renders)


@pytest.fixture
def one_torch_thread():
    """Small tensors: one torch thread is faster, and immune to the other core being busy; restored after."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def parkour_home(tmp_path, monkeypatch):
    """A private `$PARKOUR_HOME` (MLflow store, artifacts, index, work dirs, user terrains) for one test."""
    home = tmp_path / "parkour_home"
    monkeypatch.setenv("PARKOUR_HOME", str(home))
    monkeypatch.delenv("PARKOUR_TRACKING_URI", raising=False)
    return home


@pytest.fixture(scope="session")
def _mlflow_template(tmp_path_factory):
    """An initialised, empty MLflow SQLite store: creating one runs MLflow's schema migrations (seconds)."""
    from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

    path = tmp_path_factory.mktemp("mlflow_template") / "mlflow.db"
    SqlAlchemyStore(f"sqlite:///{path}", (path.parent / "artifacts").as_uri())
    return path


@pytest.fixture
def store_home(parkour_home, _mlflow_template):
    """`parkour_home` with an empty MLflow store already initialised in it (a copy, not a fresh migration)."""
    import shutil

    parkour_home.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(_mlflow_template, parkour_home / "mlflow.db")
    return parkour_home
