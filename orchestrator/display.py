"""How a run shows itself: stage events and per-stage progress bars (rich on a terminal, plain lines otherwise)."""

from __future__ import annotations

from typing import Protocol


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


_STYLE = {"cached": "dim", "done": "green", "failed": "bold red", "blocked": "yellow", "running": "cyan",
          "waiting": "magenta", "warning": "yellow", "interrupted": "red"}


class RichDisplay:
    """A line per stage event, and a progress bar per running stage (iteration, steps/s, mean success...)."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.console = Console(stderr=False, highlight=False)
        self._progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                                  TimeElapsedColumn(), TextColumn("{task.fields[info]}"), console=self.console,
                                  transient=True, disable=not self.console.is_terminal)
        self._tasks: dict[str, int] = {}
        self._last: dict[str, str] = {}
        self._progress.start()

    def event(self, stage_id: str, status: str, message: str = "") -> None:
        if self._last.get(stage_id) == status and status in ("waiting", "running"):
            return
        self._last[stage_id] = status
        if status != "running" and stage_id in self._tasks:
            self._progress.remove_task(self._tasks.pop(stage_id))
        style = _STYLE.get(status, "")
        self.console.print(f"[{style}]{status:>11}[/] {stage_id}" + (f"  {message}" if message else ""))
        if status == "running":
            self._tasks[stage_id] = self._progress.add_task(stage_id, total=None, info="")

    def progress(self, stage_id: str, step: int, total: int, fields: dict[str, float]) -> None:
        task = self._tasks.get(stage_id)
        if task is None:
            return
        info = "  ".join(f"{k} {v:.3g}" for k, v in fields.items())
        self._progress.update(task, completed=step, total=total or None, info=info)

    def close(self) -> None:
        self._progress.stop()
