"""`parkour registry gc`: report and remove what crashes left in the store (registry/gc.py). Typer only at import."""

from __future__ import annotations

import typer

from orchestrator.clitools import fail, print_json


def gc_cmd(dry_run: bool = typer.Option(False, "--dry-run", help="Report only; remove nothing."),
           work: bool = typer.Option(False, "--work", help="Also remove unfinished stages' work (their checkpoints: "
                                     "those stages then start over)."),
           as_json: bool = typer.Option(False, "--json", help="Machine-readable output.")) -> None:
    """Remove what no registered version references: leftover work directories, interrupted writes, MLflow models
    that never became a version; mark runs whose driver is gone KILLED. Unfinished stages' work is kept."""
    from registry import Registry
    from registry.gc import collect

    registry = Registry()
    if not registry.home.is_dir():
        fail(f"no store at {registry.home} ($PARKOUR_HOME)")
    try:
        found = collect(registry, dry_run=dry_run, work=work)
    except OSError as e:
        fail(f"gc of {registry.home}: {e}", 1)
    if as_json:
        print_json(found.to_json())
        return
    verb = "would remove" if dry_run else "removed"
    for line in found.removed:
        typer.echo(f"{verb}: {line}")
    for line in found.kept:
        typer.echo(f"kept: {line}")
    if not found.removed and not found.kept:
        typer.echo(f"{registry.home}: nothing to clean")


def register(app: typer.Typer) -> None:
    app.command("gc")(gc_cmd)
