"""`parkour bench …`: timings printed as JSON."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import typer

from orchestrator.clitools import fail, load_or_fail, print_json

app = typer.Typer(no_args_is_help=True)

_PARKOUR = [sys.executable, "-c", "import sys; from orchestrator.cli import app; sys.argv[0] = 'parkour'; app()"]


def _time(argv: list[str], repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        proc = subprocess.run(argv, capture_output=True, text=True)
        out.append(time.perf_counter() - t)
        if proc.returncode != 0:
            fail(f"`{' '.join(argv[3:])}` exited {proc.returncode}: {proc.stderr.strip()[-300:]}", 1)
    return out


def _report(name: str, walls: list[float], goal: float, **extra) -> dict:
    return {"bench": name, **extra, "repeat": len(walls), "wall_s": [round(w, 3) for w in walls],
            "median_s": round(statistics.median(walls), 3), "min_s": round(min(walls), 3), "goal_s": goal,
            "ok": statistics.median(walls) <= goal}


@app.command("pipeline")
def pipeline_cmd(file: Path = typer.Argument(..., help="A pipeline whose stages are all cached."),
                 repeat: int = typer.Option(3, "--repeat", min=1),
                 as_json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Wall time of a fully cached `parkour pipeline run FILE` (goal: 3 s for full.yaml)."""
    from orchestrator.plan import plan
    from registry import Registry

    pipeline = load_or_fail(file)
    rows = plan(pipeline, Registry())
    todo = [r.id for r in rows if r.status != "cached"]
    if todo:
        fail(f"{len(todo)} of {len(rows)} stages are not cached ({', '.join(todo[:4])}"
             f"{', ...' if len(todo) > 4 else ''}); run `parkour pipeline run {file}` first", 1)
    walls = _time([*_PARKOUR, "pipeline", "run", str(file), "--json"], repeat)
    result = _report("pipeline_cached_run", walls, 3.0, pipeline=str(file), stages=len(rows))
    print_json(result) if as_json else typer.echo(f"{file}: median {result['median_s']} s over {repeat} runs")


@app.command("help")
def help_cmd(repeat: int = typer.Option(5, "--repeat", min=1),
             as_json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Wall time of `parkour --help` (goal: 1 s; heavy imports stay inside commands)."""
    result = _report("parkour_help", _time([*_PARKOUR, "--help"], repeat), 1.0)
    print_json(result) if as_json else typer.echo(f"parkour --help: median {result['median_s']} s")


def register_top_level(root: typer.Typer) -> None:
    """No top-level commands."""
