"""The report's matrix fits a 1400 px page: a matrix wider than the page scrolls in its own box instead of clipping
its last columns, and long policy names wrap in small header cells."""

from __future__ import annotations

import re

from orchestrator.report.html import STYLE, matrix_html, page
from stages.evaluate.table import Cell, SuccessMatrix


def _rule(selector: str) -> str:
    found = re.search(re.escape(selector) + r"\{([^}]*)\}", STYLE)
    assert found, f"no CSS rule for {selector}"
    return found.group(1)


def test_a_matrix_wider_than_the_page_scrolls_in_its_own_box():
    policies = [f"demo_laptop_student_finetuned_{i}" for i in range(15)]  # 15 long names: ~4000 px unwrapped
    matrix = SuccessMatrix([Cell(p, "walk", 0.5, 20) for p in policies])
    html = page("r", [matrix_html(matrix)])
    box = re.search(r"<div class=wide><table class=matrix>.*?</table></div>", html)
    assert box and all(p in box.group(0) for p in policies)
    assert "overflow-x:auto" in _rule(".wide")
    header = _rule("table.matrix th")
    assert "overflow-wrap:anywhere" in header and "max-width" in header
