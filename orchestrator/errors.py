"""Errors a user sees as one line: `file:line: field.path: what is wrong`."""

from __future__ import annotations


class PipelineError(ValueError):
    def __init__(self, message: str, file: str = "", line: int | None = None, field: str = ""):
        self.file, self.line, self.field, self.message = file, line, field, message
        where = f"{file}:{line}" if file and line else file
        text = ": ".join(p for p in (where, field, message) if p)
        super().__init__(" ".join(text.split()))  # one line, always


def dotted(path: tuple) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out
