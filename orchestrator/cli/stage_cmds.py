"""`parkour stage run KIND --config FILE.yaml`: one stage outside a pipeline, cached and registered the same way;
`parkour config-docs`: the reference of the stage kinds' configs (orchestrator/config_docs.py)."""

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
    """`parkour config-docs` (`parkour evaluate` and `parkour report` live in eval_cmds)."""

    @root.command("config-docs")
    def config_docs_cmd(out: Path = typer.Option(Path("docs/config.md"), "--out", help="Markdown file to write."),
                        check: bool = typer.Option(False, "--check", help="Write nothing; exit 1 if --out is not "
                                                   "current.")) -> None:
        """The config reference of every stage kind (field, type, default, description), from the pydantic models."""
        from orchestrator.config_docs import COMMAND, render, write

        if check:
            if not out.is_file() or out.read_text() != render():
                fail(f"{out} is out of date: run `{COMMAND}`", 1)
            typer.echo(f"{out} is current")
            return
        typer.echo(f"{out}: {'written' if write(out) else 'unchanged'}")
