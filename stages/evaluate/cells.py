"""Finished (policy, terrain) cells of an evaluation, one JSON line each, so a restarted stage skips them.

A line is written with one `write` on a file opened for appending and fsync'd, so a crash leaves whole lines plus
at most one torn tail; the torn tail is cut off when the file is opened again.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from stages.evaluate.table import wilson_interval

CELLS_FILE = "cells.jsonl"


@dataclass(frozen=True)
class CellRecord:
    policy: str  # the artifact reference (name@vN)
    terrain: str
    difficulty: float
    episodes: int  # roll-outs asked for
    success_rate: float
    counted: int  # roll-outs counted (k per env, k * envs >= episodes)
    successes: int
    distinct_courses: int  # courses (tile, spawn/goal pair) among the counted roll-outs

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.counted)

    @property
    def key(self) -> str:
        return cell_key(self.policy, self.terrain, self.difficulty, self.episodes)


def cell_key(policy: str, terrain: str, difficulty: float, episodes: int) -> str:
    return json.dumps([policy, terrain, round(float(difficulty), 9), int(episodes)])


class CellStore:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.cells: dict[str, CellRecord] = {}
        self._load()

    def _load(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):  # a line cut short by a kill: drop it, so the next append starts a fresh line
            with open(self.path, "r+b") as f:
                f.truncate(end)
        for line in data[:end].splitlines():
            try:
                rec = CellRecord(**json.loads(line))
            except (ValueError, TypeError):
                continue  # not one of ours (or of an older layout); the cell is simply evaluated again
            self.cells[rec.key] = rec

    def get(self, policy: str, terrain: str, difficulty: float, episodes: int) -> CellRecord | None:
        return self.cells.get(cell_key(policy, terrain, difficulty, episodes))

    def add(self, rec: CellRecord) -> None:
        line = (json.dumps(asdict(rec)) + "\n").encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line)
            os.fsync(fd)
        finally:
            os.close(fd)
        self.cells[rec.key] = rec
