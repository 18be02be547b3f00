"""No function in the product (sim, terrains, stages, registry, orchestrator) runs over 60 lines unless its
docstring says why (a line starting "Long because"): a long function is split into helpers that say what they do."""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRODUCT = ("sim", "terrains", "stages", "registry", "orchestrator")
MAX_LINES = 60
REASON = "Long because"


def long_functions(source: str, where: str) -> list[str]:
    """`file:line name (N lines)` of each function (methods and nested ones included) longer than MAX_LINES from
    its `def` to its last line, whose docstring has no line starting with REASON."""
    out = []
    for node in ast.walk(ast.parse(source, where)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines = node.end_lineno - node.lineno + 1
            doc = ast.get_docstring(node) or ""
            if lines > MAX_LINES and not any(ln.strip().startswith(REASON) for ln in doc.splitlines()):
                out.append(f"{where}:{node.lineno} {node.name} ({lines} lines)")
    return out


def test_no_product_function_is_over_60_lines_without_a_reason():
    offenders = [f for pkg in PRODUCT for path in sorted((ROOT / pkg).rglob("*.py"))
                 for f in long_functions(path.read_text(), str(path.relative_to(ROOT)))]
    assert not offenders, "split these, or say why in the docstring (a line starting 'Long because'):\n" + \
        "\n".join(offenders)


def _function(lines: int, doc: str = "") -> str:
    body = "".join(f"    x{i} = {i}\n" for i in range(lines - 1 - bool(doc)))
    return f"def f():\n{textwrap.indent(repr(doc), '    ') + chr(10) if doc else ''}{body}"


def test_the_check_counts_lines_and_reads_the_reason():
    assert long_functions(_function(60), "a.py") == []
    assert long_functions(_function(61), "a.py") == ["a.py:1 f (61 lines)"]
    assert long_functions(_function(61, "Sums x.\n\nLong because it is one table."), "a.py") == []
    assert long_functions(_function(61, "Long, but no reason given."), "a.py") == ["a.py:1 f (61 lines)"]
    nested = "class C:\n" + textwrap.indent(_function(70), "    ")
    assert long_functions(nested, "b.py") == ["b.py:2 f (70 lines)"]
