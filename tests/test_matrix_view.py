"""The success matrix on the terminal: a table, never raw Markdown, that keeps to the terminal's width."""

from __future__ import annotations

from rich.console import Console

from orchestrator.cli.matrix_view import matrix_view
from stages.evaluate.table import Cell, SuccessMatrix


def _render(matrix: SuccessMatrix, width: int) -> list[str]:
    console = Console(width=width, force_terminal=False, color_system=None)
    with console.capture() as out:
        console.print(matrix_view(matrix, width))
    return [ln.rstrip() for ln in out.get().splitlines()]


def _matrix(policies: list[str]) -> SuccessMatrix:
    cells = [Cell(p, t, (i + 1) / 20 if t == "walk" else 0.0, 20, 20)
             for i, p in enumerate(policies) for t in ("walk", "climb", "parkour_line")]
    return SuccessMatrix(cells, policies, column_groups={policies[0]: "imported"})


def test_a_small_matrix_shows_names_rates_and_intervals():
    lines = _render(_matrix(["expert", "student"]), 80)
    assert lines[0].split() == ["terrain", "expert", "student"] and lines[1].split() == ["imported"]
    walk = next(ln for ln in lines if ln.startswith("walk"))
    assert walk.split() == ["walk", "5.0", "(1–24)", "10.0", "(3–30)"]
    assert "|" not in "".join(lines) and any("" == ln for ln in lines)  # a rule between Table 3's row groups
    assert lines[-1] == "rates in %, 95 % Wilson intervals in brackets"


def test_a_wide_matrix_narrows_to_the_terminal_with_a_legend():
    names = [f"demo_laptop_student_finetuned_{i}" for i in range(9)]
    lines = _render(_matrix(names), 80)
    assert all(len(ln) <= 80 for ln in lines), lines
    assert lines[0].split() == ["terrain", *(f"[{i + 1}]" for i in range(9))]
    assert next(ln for ln in lines if ln.startswith("walk")).split()[1:3] == ["5.0", "10.0"]  # rates alone
    assert f"[1] {names[0]} (imported)" in lines and f"[9] {names[8]}" in lines
    assert lines[-1] == "rates in %; the 95 % intervals are in the report and in --json"
