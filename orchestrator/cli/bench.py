"""`parkour bench …`: timings printed as JSON (orchestrator/bench/ runs them)."""

from __future__ import annotations

from pathlib import Path

import typer

from orchestrator.clitools import fail, load_or_fail, print_json

app = typer.Typer(no_args_is_help=True)


@app.command("pipeline")
def pipeline_cmd(file: Path = typer.Argument(..., help="A pipeline whose stages are all cached."),
                 repeat: int = typer.Option(3, "--repeat", min=1),
                 as_json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Wall time of a fully cached `parkour pipeline run FILE` (goal: 3 s for full.yaml)."""
    from orchestrator.bench import BenchError
    from orchestrator.bench.timing import cached_pipeline_run

    try:
        result = cached_pipeline_run(load_or_fail(file), file, repeat)
    except BenchError as e:
        fail(str(e), e.code)
    print_json(result) if as_json else typer.echo(f"{file}: median {result['median_s']} s over {repeat} runs")


@app.command("help")
def help_cmd(repeat: int = typer.Option(5, "--repeat", min=1),
             as_json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Wall time of `parkour --help` (goal: 1 s; heavy imports stay inside commands)."""
    from orchestrator.bench import BenchError
    from orchestrator.bench.timing import help_time

    try:
        result = help_time(repeat)
    except BenchError as e:
        fail(str(e), e.code)
    print_json(result) if as_json else typer.echo(f"parkour --help: median {result['median_s']} s")


def register_top_level(root: typer.Typer) -> None:
    """No top-level commands."""
