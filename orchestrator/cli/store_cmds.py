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


def rebuild_index_cmd() -> None:
    """Rebuild the registry index (lineage, aliases, fast lookups) from MLflow's model versions: for an index.db
    that is damaged or lost. The old file is kept beside it."""
    from registry import Registry, RegistryError

    try:
        adopted, skipped = Registry().rebuild_index()
    except RegistryError as e:
        fail(str(e), 1)
    typer.echo(f"index rebuilt from MLflow: {adopted} version(s)")
    for ref in skipped:
        typer.echo(f"skipped {ref}: its files are damaged or missing (rebuild it with `--force` on its stage)",
                   err=True)


class OneLineErrors(typer.Typer):
    """The `parkour` app: an unusable store (a damaged index or MLflow database, `$PARKOUR_HOME` not a writable
    directory) or a failed file operation (a full disk) that reaches the top of any command is printed as one
    `error:` line naming the file, exit status 1, instead of a traceback."""

    def __call__(self, *args, **kwargs):
        from registry.errors import StoreError

        try:
            return super().__call__(*args, **kwargs)
        except (StoreError, OSError) as e:
            if isinstance(e, OSError) and e.strerror:
                where = f"{e.filename}: " if e.filename else ""
                message = f"{where}{e.strerror}"
            else:
                message = str(e)
            typer.echo(f"error: {' '.join(message.split())}", err=True)
            raise SystemExit(1) from None


def register(app: typer.Typer) -> None:
    app.command("gc")(gc_cmd)
    app.command("rebuild-index")(rebuild_index_cmd)
