"""How a run shows itself: a line per stage event, and each running stage's progress (step / total, its rates and
success, an ETA). On a terminal that is one updating bar per running stage; otherwise (CI, nohup, a log file) a plain
line every so often (`PARKOUR_PROGRESS_EVERY`, default every 30 s or 10 %). The last progress a stage reported is
printed with its final event, so the final numbers stay on screen."""

from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass, field
from typing import Protocol

PROGRESS_ENV = "PARKOUR_PROGRESS_EVERY"
DEFAULT_EVERY = "30s,10%"


class Display(Protocol):
    def event(self, stage_id: str, status: str, message: str = "") -> None: ...

    def progress(self, stage_id: str, step: int, total: int, fields: dict[str, float]) -> None: ...

    def close(self) -> None: ...


class NullDisplay:
    def __init__(self) -> None:
        self.events: list[tuple[str, str, str]] = []

    def event(self, stage_id: str, status: str, message: str = "") -> None:
        self.events.append((stage_id, status, message))

    def progress(self, stage_id: str, step: int, total: int, fields: dict[str, float]) -> None:
        pass

    def close(self) -> None:
        pass


@dataclass(frozen=True)
class Every:
    """When a plain (non-terminal) progress line is due: after `seconds`, after a `fraction` of the total, or after
    `steps` steps since the last line, whichever comes first (0: that criterion is off)."""

    seconds: float = 0.0
    fraction: float = 0.0
    steps: int = 0


def parse_every(text: str) -> Every:
    """`30s`, `2m`, `10%`, `25` (steps), or several joined by commas."""
    seconds, fraction, steps = 0.0, 0.0, 0
    for part in filter(None, (p.strip() for p in text.split(","))):
        m = re.fullmatch(r"(\d+(?:\.\d*)?)\s*(s|m|%)?", part)
        if not m or float(m[1]) <= 0 or (m[2] is None and not m[1].isdigit()):
            raise ValueError(f"progress interval {part!r}: expected e.g. 30s, 2m, 10% or 25 (steps)")
        value, unit = float(m[1]), m[2]
        if unit in ("s", "m"):
            seconds = value * (60.0 if unit == "m" else 1.0)
        elif unit == "%":
            fraction = min(value / 100.0, 1.0)
        else:
            steps = int(value)
    if not (seconds or fraction or steps):
        raise ValueError(f"progress interval {text!r}: expected e.g. 30s, 2m, 10% or 25 (steps)")
    return Every(seconds, fraction, steps)


def format_duration(seconds: float) -> str:
    s = int(round(seconds))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


def _si(v: float) -> str:
    for div, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(v) >= div:
            return f"{v / div:.3g}{suffix}"
    return f"{v:.3g}"


def format_fields(fields: dict[str, float]) -> str:
    """`1.2k steps/s, success 12%` from a stage's progress fields (rates as `x/s`, success as a percentage)."""
    parts = []
    for k, v in fields.items():
        if v is None or not math.isfinite(v):
            continue  # e.g. no episode ended yet: no success to show
        if k.endswith("_per_s"):
            parts.append(f"{_si(v)} {k[:-len('_per_s')].replace('_', ' ')}/s")
        elif k == "success" or k.startswith("success_"):
            parts.append(f"{k.replace('_', ' ')} {v:.0%}")
        else:
            parts.append(f"{k.replace('_', ' ')} {v:.3g}")
    return ", ".join(parts)


@dataclass
class _Track:
    """What the display has seen of one running stage."""

    started: float
    step: int = 0
    total: int = 0
    fields: dict[str, float] = field(default_factory=dict)
    first: tuple[float, int] | None = None  # (time, step) of the first report: the rate is measured from there
    line: tuple[float, int] | None = None  # (time, step) of the last plain line

    def update(self, now: float, step: int, total: int, fields: dict[str, float]) -> bool:
        changed = (step, total) != (self.step, self.total)
        if self.first is None or step < self.first[1]:  # a restarted count (a new phase) restarts the rate
            self.first = (now, step)
        self.step, self.total, self.fields = step, total, dict(fields)
        return changed

    def eta(self, now: float) -> float | None:
        if self.first is None or self.step <= self.first[1] or not self.total or self.step >= self.total:
            return None
        rate = (self.step - self.first[1]) / max(now - self.first[0], 1e-9)
        return (self.total - self.step) / rate

    def due(self, now: float, every: Every) -> bool:
        if self.line is None:
            return True
        t, s = self.line
        if self.step == s:
            return False
        if self.step >= self.total > 0:
            return True
        return bool((every.seconds and now - t >= every.seconds)
                    or (every.steps and self.step - s >= every.steps)
                    or (every.fraction and self.total
                        and int(self.step / (every.fraction * self.total)) > int(s / (every.fraction * self.total))))

    def summary(self, now: float, eta: bool = True) -> str:
        text = f"{self.step}/{self.total}" if self.total else str(self.step)
        if self.total:
            text += f" ({self.step / self.total:.0%})"
        info = format_fields(self.fields)
        left = self.eta(now) if eta else None
        return ", ".join(p for p in (text, info, f"ETA {format_duration(left)}" if left is not None else "") if p)


_STYLE = {"cached": "dim", "done": "green", "failed": "bold red", "blocked": "yellow", "running": "cyan",
          "waiting": "magenta", "warning": "yellow", "interrupted": "red"}
_ENDED = ("done", "failed", "interrupted")


class RichDisplay:
    """A line per stage event; the progress of each running stage as a bar on a terminal, as a plain line every
    `every` (default: `$PARKOUR_PROGRESS_EVERY`, else every 30 s or 10 %) otherwise."""

    def __init__(self, every: Every | str | None = None, console=None, clock=time.monotonic) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        self.console = console or Console(stderr=False, highlight=False)
        warning = ""
        if isinstance(every, str):
            every = parse_every(every)
        elif every is None:
            try:
                every = parse_every(os.environ.get(PROGRESS_ENV) or DEFAULT_EVERY)
            except ValueError as e:  # a bad environment must not stop a run: say so, use the default
                warning, every = f"${PROGRESS_ENV}: {e}; using {DEFAULT_EVERY}", parse_every(DEFAULT_EVERY)
        self.every, self.clock = every, clock
        self.live = self.console.is_terminal
        self._progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(bar_width=24),
                                  MofNCompleteColumn(), TextColumn("{task.fields[info]}"), console=self.console,
                                  transient=True, disable=not self.live)
        self._tasks: dict[str, int] = {}
        self._tracks: dict[str, _Track] = {}
        self._last: dict[str, str] = {}
        self._progress.start()
        if warning:
            self.event("-", "warning", warning)

    def _print(self, text: str) -> None:
        self.console.print(text, soft_wrap=True, highlight=False)  # never break a line (a path, an error) at the console's width

    def event(self, stage_id: str, status: str, message: str = "") -> None:
        if self._last.get(stage_id) == status and status in ("waiting", "running"):
            return
        self._last[stage_id] = status
        if status != "running" and stage_id in self._tasks:
            self._progress.remove_task(self._tasks.pop(stage_id))
        track = self._tracks.pop(stage_id, None) if status != "running" else None
        from rich.markup import escape

        style = _STYLE.get(status, "")
        line = f"[{style}]{status:>11}[/] {escape(stage_id)}" + (f"  {escape(message)}" if message else "")
        if track is not None and status in _ENDED and (track.step or track.total):
            elapsed = format_duration(self.clock() - track.started)
            line += f"  [dim]({track.summary(self.clock(), eta=False)}; {elapsed})[/]"
        self._print(line)
        if status == "running":
            self._tracks[stage_id] = _Track(started=self.clock())
            self._tasks[stage_id] = self._progress.add_task(stage_id, total=None, info="")

    def progress(self, stage_id: str, step: int, total: int, fields: dict[str, float]) -> None:
        track = self._tracks.get(stage_id)
        if track is None:
            return
        now = self.clock()
        track.update(now, step, total, fields)
        if self.live:
            left = track.eta(now)
            info = ", ".join(p for p in (format_fields(fields), f"ETA {format_duration(left)}" if left else "") if p)
            self._progress.update(self._tasks[stage_id], completed=step, total=total or None, info=info)
        elif track.due(now, self.every):
            track.line = (now, step)
            self._print(f"{'progress':>11} {stage_id}  {track.summary(now)}")

    def close(self) -> None:
        self._progress.stop()
