"""The report as one self-contained HTML page: every picture and video inlined as a data: URI, no scripts, no
network. The success matrix is a heat-map (the cell's colour is its rate) with each rate's 95 % interval."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from stages.evaluate.table import SuccessMatrix

STYLE = """
body{font:14px/1.45 system-ui,sans-serif;margin:24px;max-width:1400px;color:#222}
h1{font-size:22px}h2{font-size:18px;margin-top:32px;border-bottom:1px solid #ccc}h3{font-size:15px}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}
th{background:#f0f0f0;font-weight:600}td.t{text-align:left;font-family:monospace}
td.c small{color:#333}table.lineage td,table.lineage th{text-align:left}tr.sep td{border-top:3px solid #555}
.note{color:#555;font-size:13px}.warn{background:#fff4d6;border-left:4px solid #e0a000;padding:4px 8px;margin:4px 0}
.policy{display:inline-block;vertical-align:top;margin:0 18px 18px 0}
img,video{max-width:100%}
/* a matrix of many policies is wider than the page: it scrolls in its box, and a long policy name wraps */
.wide{overflow-x:auto;max-width:100%}table.matrix th{font-size:12px;max-width:9em;overflow-wrap:anywhere}
"""


def esc(x) -> str:
    return html.escape(str(x))


def data_uri(path: Path) -> str:
    mime = {".png": "image/png", ".jpg": "image/jpeg", ".mp4": "video/mp4"}[path.suffix]
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode()}"


def heat(rate: float) -> str:
    """Background colour of a cell: white at 0 %, deep green at 100 % (dark text stays legible)."""
    g = rate / 100.0
    r, gg, b = (int(round(255 + (v - 255) * g)) for v in (70, 170, 90))
    return f"#{r:02x}{gg:02x}{b:02x}"


def matrix_html(matrix: SuccessMatrix) -> str:
    """Terrains as rows in Table 3's groups, policies as columns (grouped when `column_groups` says how)."""
    head = "".join(f"<th>{esc(p)}</th>" for p in matrix.policies)
    rows = [f"<tr><th>Terrain</th>{head}</tr>"]
    if matrix.column_groups:
        rows.append("<tr><th class=note>policy</th>" + "".join(
            f"<th class=note>{esc(matrix.column_groups.get(p, ''))}</th>" for p in matrix.policies) + "</tr>")
    for gi, group in enumerate(matrix.groups):
        for ti, t in enumerate(group):
            cells = []
            for p in matrix.policies:
                c = matrix.cells.get((p, t))
                if c is None:
                    cells.append("<td>–</td>")
                    continue
                lo, hi = c.interval
                rate = 100 * c.success_rate
                text = f"{rate:.1f}"
                text = f"<b>{text}</b>" if matrix.bold(p, t) else text
                title = f"{c.successes} of {c.episodes} roll-outs" + (
                    f" on {c.distinct_courses} courses" if c.distinct_courses is not None else "")
                cells.append(f'<td class=c style="background:{heat(rate)}" title="{esc(title)}">{text}'
                             f"<br><small>{100 * lo:.0f}–{100 * hi:.0f}</small></td>")
            cls = ' class=sep' if gi and ti == 0 else ""
            rows.append(f"<tr{cls}><td class=t>{esc(t)}</td>{''.join(cells)}</tr>")
    return "<div class=wide><table class=matrix>" + "".join(rows) + "</table></div>"


def lineage_html(policies: list[dict]) -> str:
    """One row per policy: kind, what made it, its parents, what it trained on."""
    rows = ["<tr><th>policy</th><th>kind</th><th>made by</th><th>parents</th><th>trained on</th></tr>"]
    for p in policies:
        rows.append("<tr>" + "".join(f"<td class=t>{esc(v)}</td>" for v in (
            p["name"], p.get("kind", ""), p.get("made_by", ""), ", ".join(p.get("parents", ())) or "–",
            p.get("trained_on", "") or "–")) + "</tr>")
    return "<table class=lineage>" + "".join(rows) + "</table>"


def page(title: str, sections: list[str], subtitle: str = "") -> str:
    return ("<!doctype html><html lang=en><meta charset=utf-8><title>" + esc(title) + "</title><style>" + STYLE +
            "</style><body><h1>" + esc(title) + "</h1>" + (f"<p class=note>{esc(subtitle)}</p>" if subtitle else "")
            + "\n".join(sections) + "</body></html>")
