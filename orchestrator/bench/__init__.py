"""The benchmarks behind `parkour bench …` and `parkour sim depth-bench`, apart from the command line: each returns
the JSON-able result its command prints, or raises `BenchError` (the one-line message and the exit code). The
commands in orchestrator/cli/ only read flags and print."""

from __future__ import annotations


class BenchError(ValueError):
    """A benchmark that cannot run: one line for the user, and the exit code the command ends with."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


class BadOption(ValueError):
    """A flag's value the benchmark refuses: the command reports it as a bad parameter (usage error)."""
