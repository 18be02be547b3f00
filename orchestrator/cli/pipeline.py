"""`parkour pipeline plan|run|status` and the top-level `parkour add-terrain`."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from orchestrator.clitools import fail, load_or_fail, print_json, sigterm_as_interrupt, split_ids

app = typer.Typer(no_args_is_help=True)

_FILE = typer.Argument(..., help="Pipeline YAML file.", show_default=False)
_FORCE = typer.Option(None, "--force", help="Rerun this stage even if cached (repeatable, or comma-separated).")
_JSON = typer.Option(False, "--json", help="Machine-readable output.")
_ONLY = typer.Option(None, "--stage", help="Only this stage and the stages it needs (repeatable, or comma-separated).")


def _load(file: Path, only: Optional[list[str]]):
    pipeline = load_or_fail(file)
    try:
        return pipeline.only(split_ids(only)) if only else pipeline
    except KeyError as e:
        fail(e.args[0])


def _print_plan(rows, as_json: bool, pipeline=None) -> None:
    from orchestrator.expand import fan_in

    fan = fan_in(pipeline) if pipeline is not None else {}
    if as_json:
        print_json([{"id": r.id, "kind": r.kind, "status": r.status, "key": r.key, "artifact": r.artifact,
                     "reason": r.reason, **({"from": fan[r.id]} if r.id in fan else {})} for r in rows])
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("stage", "kind", "status", "artifact / reason", *(("from",) if fan else ()), box=None)
    style = {"cached": "dim", "run": "cyan", "blocked": "yellow"}
    for r in rows:
        why = f"after {fan[r.id]}" if r.id in fan and r.reason.startswith("after ") else r.reason  # a group short
        table.add_row(r.id, r.kind, f"[{style[r.status]}]{r.status}[/]", r.artifact or why,
                      *((fan.get(r.id, ""),) if fan else ()))
    Console().print(table)


@app.command("plan")
def plan_cmd(file: Path = _FILE, force: Optional[list[str]] = _FORCE, as_json: bool = _JSON,
             only: Optional[list[str]] = _ONLY) -> None:
    """Show what a run would do: each stage cached, run or blocked."""
    from orchestrator.plan import plan
    from registry import Registry

    pipeline = _load(file, only)
    try:
        rows = plan(pipeline, Registry(), pipeline.members(split_ids(force)))
    except KeyError as e:
        fail(e.args[0])
    _print_plan(rows, as_json, pipeline)


@app.command("run")
def run_cmd(file: Path = _FILE,
            executor: Optional[str] = typer.Option(None, "--executor", help="local or ray (default: the file's)."),
            force: Optional[list[str]] = _FORCE,
            dry_run: bool = typer.Option(False, "--dry-run", help="Print the plan; run nothing."),
            as_json: bool = _JSON, only: Optional[list[str]] = _ONLY,
            every: Optional[str] = typer.Option(None, "--progress-every", help="Off a terminal: a progress line "
                                                "every 30s, 2m, 10% or N steps; comma-separated: whichever comes "
                                                "first (default: $PARKOUR_PROGRESS_EVERY, else 30s,10%)."),
            until_settled: Optional[str] = typer.Option(None, "--until-settled", help="A comparison of the file's "
                                                        "`comparisons:`: add a seed to both arms and run again until "
                                                        "its 95 % interval excludes 0."),
            max_seeds: int = typer.Option(10, "--max-seeds", min=1, help="With --until-settled: the most seeds an "
                                          "arm gets.")) -> None:
    """Run the pipeline: reuse cached stages, resume interrupted ones, run the rest in parallel."""
    pipeline = _load(file, only)
    if executor not in (None, "local", "ray"):
        fail(f"--executor: expected local or ray, got {executor!r}")
    if dry_run:
        return plan_cmd(file, force, as_json, only)
    if until_settled is not None:
        return _until_settled(file, until_settled, max_seeds, executor, as_json, every)
    from orchestrator.display import NullDisplay, RichDisplay
    from orchestrator.engine import Engine
    from orchestrator.errors import PipelineError
    from registry import Registry

    try:
        display = NullDisplay() if as_json else RichDisplay(every)
    except ValueError as e:
        fail(f"--progress-every: {e}")
    sigterm_as_interrupt()
    try:
        report = Engine(pipeline, Registry(), display).run(executor=executor,
                                                           force=pipeline.members(split_ids(force)))
    except KeyError as e:
        fail(e.args[0])
    except PipelineError as e:  # a registry ref missing or of the wrong kind: before any work
        display.close()
        fail(str(e))
    except ImportError as e:
        fail(f"executor {executor or pipeline.executor.kind}: {e}")
    except KeyboardInterrupt:
        display.close()
        typer.echo("interrupted: running stages keep their checkpoints and resume at the next run", err=True)
        raise typer.Exit(130)
    display.close()
    if as_json:
        print_json(report.to_json())
    else:
        n = {s: sum(1 for o in report.stages if o.status == s) for s in ("cached", "done", "failed", "blocked")}
        typer.echo(f"{pipeline.name}: {n['done']} ran, {n['cached']} cached, {n['failed']} failed, "
                   f"{n['blocked']} blocked")
        for o in report.stages:
            if o.status == "failed":
                typer.echo(f"failed {o.id}: {o.error}", err=True)
    if not report.ok:
        raise typer.Exit(1)


def _until_settled(file: Path, name: str, max_seeds: int, executor, as_json: bool, every) -> None:
    from orchestrator.display import NullDisplay, RichDisplay
    from orchestrator.errors import PipelineError
    from orchestrator.settle import run_until_settled

    display = NullDisplay() if as_json else RichDisplay(every)
    sigterm_as_interrupt()
    try:
        rounds = run_until_settled(file, name, max_seeds, executor=executor, display=display,
                                   say=lambda text: None if as_json else typer.echo(text))
    except (PipelineError, KeyError) as e:
        display.close()
        fail(str(e.args[0] if isinstance(e, KeyError) else e))
    except KeyboardInterrupt:
        display.close()
        typer.echo("interrupted: running stages keep their checkpoints and resume at the next run", err=True)
        raise typer.Exit(130)
    display.close()
    last = rounds[-1]
    if as_json:
        print_json({"comparison": name, "rounds": [{"seeds": r.seeds, "ok": r.report.ok, **r.comparison.to_json()}
                                                   for r in rounds]})
    elif not last.comparison.settled:
        why = "a stage failed" if not last.report.ok else f"--max-seeds {max_seeds} spent"
        typer.echo(f"{name}: stopped at {last.seeds} seed(s) an arm, not settled ({why})")
    if not last.report.ok:
        raise typer.Exit(1)


@app.command("status")
def status_cmd(file: Path = _FILE, as_json: bool = _JSON) -> None:
    """Each stage: done (artifact), running, failed (error), resumable, pending or blocked."""
    from orchestrator.display import format_fields
    from orchestrator.status import pipeline_status
    from registry import Registry

    rows = pipeline_status(load_or_fail(file), Registry())
    if as_json:
        print_json(rows)
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("stage", "kind", "status", "detail", box=None)
    for r in rows:
        detail = r["artifact"] or r["error"] or r["reason"]
        if r["progress"] and r["status"] in ("running", "resumable"):
            prog = r["progress"]
            detail = ", ".join(p for p in (f"step {prog['step']}/{prog['total']}",
                                           format_fields(prog.get("fields", {}))) if p)
        table.add_row(r["id"], r["kind"], r["status"], detail or "")
    Console().print(table)


def register_top_level(root: typer.Typer) -> None:
    from orchestrator.cli.terrain_cmds import add_terrain

    root.command("add-terrain")(add_terrain)
