"""A success matrix on the terminal, in the layout of the paper's Table 3 (terrains as rows, policies as columns, the
best of each row bold), narrowed to the terminal's width: each rate with its 95 % interval where that fits, else the
rate alone; the policies' names as column heads where they fit, else numbers with a legend underneath."""

from __future__ import annotations

from rich.console import Console, Group
from rich.table import Table
from rich.text import Text


def _cell(matrix, policy: str, terrain: str, with_interval: bool) -> str:
    rate = matrix.rate(policy, terrain)
    return matrix.cell_text(policy, terrain) if with_interval or rate is None else f"{rate:.1f}"


def _width(matrix, heads: list[str], with_interval: bool) -> int:
    first = max(len("terrain"), *(len(t) for t in matrix.terrains))
    cols = [max(len(h), *(len(_cell(matrix, p, t, with_interval)) for t in matrix.terrains))
            for h, p in zip(heads, matrix.policies)]
    return first + sum(c + 2 for c in cols)


def matrix_view(matrix, width: int):
    """A rich renderable of `matrix` (stages.evaluate.table.SuccessMatrix) at most `width` columns wide where it can."""
    names = list(matrix.policies)
    numbers = [f"[{i + 1}]" for i in range(len(names))]
    layouts = [(names, True), (numbers, True), (names, False), (numbers, False)]
    heads, with_interval = next((lay for lay in layouts if _width(matrix, *lay) <= width), layouts[-1])
    table = Table(box=None, pad_edge=False, header_style="bold", padding=(0, 1))
    table.add_column("terrain", no_wrap=True)
    for head in heads:
        table.add_column(head, justify="right", no_wrap=True)
    if matrix.column_groups and heads is names:
        table.add_row("", *(Text(matrix.column_groups.get(p, ""), style="dim") for p in names))
    for gi, group in enumerate(matrix.groups):
        if gi:
            table.add_row()  # the paper's rule between row groups
        for t in group:
            table.add_row(t, *(Text(_cell(matrix, p, t, with_interval), style="bold" if matrix.bold(p, t) else "")
                               for p in names))
    parts = [table]
    if heads is numbers:
        legend = [f"[{i + 1}] {p}" + (f" ({matrix.column_groups[p]})" if p in matrix.column_groups else "")
                  for i, p in enumerate(names)]
        parts.append(Text("\n".join(legend)))
    note = "rates in %, 95 % Wilson intervals in brackets" if with_interval else \
        "rates in %; the 95 % intervals are in the report and in --json"
    parts.append(Text(note, style="dim"))
    return Group(*parts)


def print_matrix(matrix, title: str | None = None) -> None:
    """On stdout at the terminal's width (80 columns when piped, or $COLUMNS); lines without trailing blanks."""
    import typer

    console = Console(highlight=False)
    with console.capture() as out:
        if title:
            console.print(Text(title, style="bold"))
        console.print(matrix_view(matrix, console.width))
    typer.echo("\n".join(line.rstrip() for line in out.get().splitlines()))
