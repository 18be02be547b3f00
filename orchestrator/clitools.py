"""Helpers shared by the `parkour` sub-commands (typer only at import time)."""

from __future__ import annotations

import json
import sys
from typing import Any, NoReturn

import typer


def fail(message: str, code: int = 2) -> NoReturn:
    typer.echo(f"error: {' '.join(str(message).split())}", err=True)
    raise typer.Exit(code)


def print_json(data: Any) -> None:
    sys.stdout.write(json.dumps(data, indent=2, default=str) + "\n")


def split_ids(values: list[str] | None) -> set[str]:
    return {v.strip() for item in values or [] for v in item.split(",") if v.strip()}


def load_or_fail(file):
    """Load a pipeline; a bad file is one line on stderr and exit code 2 (nothing written)."""
    from orchestrator.errors import PipelineError
    from orchestrator.loader import load_pipeline

    try:
        return load_pipeline(file)
    except PipelineError as e:
        fail(str(e))


def sigterm_as_interrupt() -> None:
    """`kill` (SIGTERM) takes the same way out as Ctrl-C: workers stopped, runs marked, claims released."""
    import signal

    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (an embedding application): leave its handlers alone
        pass
