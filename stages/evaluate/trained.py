"""What a policy's artifact records of its training: its curves (curves.csv, one row per iteration), the terrains and
difficulty ranges its stage trained on (`stages.artifacts.trained_on`), and the note on an expert that scores 0 % on
its own terrain.

The evaluate stage writes those notes under its matrix, so this module is part of the evaluation's source (its
cache key); the report's drawing code is not.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Callable

from stages.artifacts import trained_on
from stages.evaluate.table import SuccessMatrix


def read_curves(path: Path) -> dict[str, list[float]]:
    """Numeric columns of a curves.csv (one row per training iteration)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols: dict[str, list[float]] = {}
    for key in (rows[0].keys() if rows else ()):
        values = []
        for row in rows:
            try:
                values.append(float(row.get(key) or "nan"))
            except ValueError:
                values.append(math.nan)
        if any(math.isfinite(v) for v in values):
            cols[key] = values
    return cols


def terrain_success(curves: dict[str, list[float]]) -> dict[str, list[float]]:
    return {k.removeprefix("success_"): v for k, v in curves.items() if k.startswith("success_")}


def zero_notes(matrix: SuccessMatrix, labels: dict[str, tuple[str, Path]], difficulty: Callable[[str], float]
               ) -> list[str]:
    """A sentence for each expert (label -> (kind, directory)) at 0 % on a terrain it trained on: the range it
    trained on and how its training ended there (a 0 % reads otherwise as a broken evaluation)."""
    notes = []
    for label, (kind, path) in labels.items():
        if kind != "expert":
            continue
        curves = terrain_success(read_curves(path / "curves.csv")) if (path / "curves.csv").is_file() else {}
        for terrain, (lo, hi) in trained_on(path).items():
            c = matrix.cells.get((label, terrain))
            if c is None or c.successes:
                continue
            end = curves.get(terrain, [])
            ended = f", and its training ended at {100 * end[-1]:.0f} % success there" if end else ""
            notes.append(f"{label} scores 0 % on its own terrain {terrain} at difficulty {difficulty(terrain):g}: it "
                         f"trained on {terrain} over difficulties {lo:g}–{hi:g}{ended}.")
    return notes
