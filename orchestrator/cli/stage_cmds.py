"""`parkour stage run KIND --config FILE.yaml`: one stage outside a pipeline, cached and registered the same way."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from orchestrator.clitools import fail, print_json, sigterm_as_interrupt

app = typer.Typer(no_args_is_help=True)


@app.command("run")
def run_cmd(kind: str = typer.Argument(..., help="Stage kind: expert, distill, finetune, evaluate, ..."),
            config: Optional[Path] = typer.Option(None, "--config", help="Stage config YAML (or {config, inputs})."),
            inputs: Optional[list[str]] = typer.Option(None, "--input", help="NAME=REF, e.g. start=distill@latest "
                                                                                 "(repeat for a list)."),
            name: Optional[str] = typer.Option(None, "--name", help="Registered name (default: the kind)."),
            force: bool = typer.Option(False, "--force", help="Run even if an identical artifact exists."),
            as_json: bool = typer.Option(False, "--json")) -> None:
    """Run one stage standalone: cached, resumable and registered like a pipeline stage."""
    from orchestrator.display import NullDisplay, RichDisplay
    from orchestrator.engine import Engine
    from orchestrator.errors import PipelineError
    from orchestrator.standalone import standalone_pipeline
    from registry import Registry

    try:
        pipeline = standalone_pipeline(kind, config, inputs or [], name)
    except PipelineError as e:
        fail(str(e))
    sigterm_as_interrupt()
    display = NullDisplay() if as_json else RichDisplay()
    sid = pipeline.order[0]
    try:
        report = Engine(pipeline, Registry(), display).run(executor="local", force={sid} if force else set())
    except KeyboardInterrupt:
        display.close()
        typer.echo("interrupted: the stage keeps its checkpoint and resumes at the next run", err=True)
        raise typer.Exit(130)
    display.close()
    outcome = report.stages[0]
    if as_json:
        print_json(outcome.to_json())
    elif outcome.status in ("done", "cached"):
        typer.echo(f"{outcome.status}: {outcome.artifact}")
    if not report.ok:
        fail(f"{sid}: {outcome.status}: {outcome.error}", 1)


def register_top_level(root: typer.Typer) -> None:
    """No top-level commands here: `parkour evaluate` and `parkour report` live in eval_cmds."""
