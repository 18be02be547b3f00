"""Wall times of whole `parkour` commands, each in a fresh interpreter: a fully cached pipeline run and `--help`."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

from orchestrator.bench import BenchError

PARKOUR = [sys.executable, "-c", "import sys; from orchestrator.cli import app; sys.argv[0] = 'parkour'; app()"]
CACHED_RUN_GOAL_S = 3.0  # full.yaml, every stage cached
HELP_GOAL_S = 1.0  # heavy imports stay inside commands


def wall_times(argv: list[str], repeat: int) -> list[float]:
    """Seconds each of `repeat` runs of `argv` took; a run that fails ends the benchmark (exit code 1)."""
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        proc = subprocess.run(argv, capture_output=True, text=True)
        out.append(time.perf_counter() - t)
        if proc.returncode != 0:
            raise BenchError(f"`{' '.join(argv[3:])}` exited {proc.returncode}: {proc.stderr.strip()[-300:]}", 1)
    return out


def summary(name: str, walls: list[float], goal: float, **extra) -> dict:
    """The JSON a timing prints: every wall time, their median and minimum, and whether the median meets `goal`."""
    return {"bench": name, **extra, "repeat": len(walls), "wall_s": [round(w, 3) for w in walls],
            "median_s": round(statistics.median(walls), 3), "min_s": round(min(walls), 3), "goal_s": goal,
            "ok": statistics.median(walls) <= goal}


def cached_pipeline_run(pipeline, file: Path, repeat: int) -> dict:
    """`parkour pipeline run FILE` timed `repeat` times; every stage must be cached already (exit code 1 if not)."""
    from orchestrator.plan import plan
    from registry import Registry

    rows = plan(pipeline, Registry())
    todo = [r.id for r in rows if r.status != "cached"]
    if todo:
        raise BenchError(f"{len(todo)} of {len(rows)} stages are not cached ({', '.join(todo[:4])}"
                         f"{', ...' if len(todo) > 4 else ''}); run `parkour pipeline run {file}` first", 1)
    walls = wall_times([*PARKOUR, "pipeline", "run", str(file), "--json"], repeat)
    return summary("pipeline_cached_run", walls, CACHED_RUN_GOAL_S, pipeline=str(file), stages=len(rows))


def help_time(repeat: int) -> dict:
    """`parkour --help` timed `repeat` times."""
    return summary("parkour_help", wall_times([*PARKOUR, "--help"], repeat), HELP_GOAL_S)
