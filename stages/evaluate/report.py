"""`parkour report`: a pipeline's success matrices and training curves as Markdown + HTML (PNG plots).

Artifacts are (name, kind, directory) triples: evaluation artifacts contribute their matrix.json, policy artifacts
their curves.csv (one row per training iteration).
"""

from __future__ import annotations

import csv
import html
import math
from pathlib import Path

from stages.evaluate.table import SuccessMatrix

# Curves worth a glance per stage; any other numeric column is left to MLflow.
CURVE_KEYS = ("mean_step_reward", "success", "episode_success_mean", "loss_value", "loss_surrogate",
              "loss_behavior", "action_std", "mean_row", "steps_per_s")


def artifacts_in_dir(root: Path) -> list[tuple[str, str, Path]]:
    """Every artifact directory directly under `root` (or `root` itself): evaluations hold matrix.json."""
    dirs = [root, *sorted(p for p in root.iterdir() if p.is_dir())]
    found = []
    for d in dirs:
        if (d / "matrix.json").is_file():
            found.append((d.name, "evaluation", d))
        elif (d / "curves.csv").is_file():
            found.append((d.name, "policy", d))
    return found


def _read_curves(path: Path) -> dict[str, list[float]]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols: dict[str, list[float]] = {}
    for key in CURVE_KEYS:
        values = []
        for row in rows:
            try:
                values.append(float(row.get(key) or "nan"))
            except ValueError:
                values.append(math.nan)
        if any(math.isfinite(v) for v in values):
            cols[key] = values
    return cols


def plot_curves(name: str, curves: dict[str, list[float]], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(curves)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 2.6), squeeze=False)
    for ax, (key, values) in zip(axes[0], curves.items()):
        ax.plot(range(len(values)), values)
        ax.set_title(key, fontsize=9)
        ax.set_xlabel("iteration", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle(name, fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=80)
    plt.close(fig)


def matrix_html(matrix: SuccessMatrix) -> str:
    head = "".join(f"<th>{html.escape(p)}</th>" for p in matrix.policies)
    rows = []
    for gi, group in enumerate(matrix.groups):
        for ti, t in enumerate(group):
            cells = []
            for p in matrix.policies:
                r = matrix.rate(p, t)
                text = "–" if r is None else f"{r:.1f}"
                cells.append(f"<td><b>{text}</b></td>" if r is not None and matrix.bold(p, t) else f"<td>{text}</td>")
            style = ' style="border-top:2px solid #444"' if gi and ti == 0 else ""
            rows.append(f"<tr{style}><td><code>{html.escape(t)}</code></td>{''.join(cells)}</tr>")
    return f"<table border=1 cellpadding=4><tr><th>Terrain</th>{head}</tr>{''.join(rows)}</table>"


def write_report(artifacts: list[tuple[str, str, Path]], out: Path, title: str) -> Path:
    """Write report.md, report.html and curves_<name>.png into `out`; return the Markdown file."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md = [f"# Report: {title}", ""]
    body = [f"<h1>Report: {html.escape(title)}</h1>"]
    for name, kind, d in artifacts:
        if (d / "matrix.json").is_file():
            matrix = SuccessMatrix.from_json((d / "matrix.json").read_text())
            md += [f"## Success rate (%): `{name}`", "", matrix.to_markdown()]
            body += [f"<h2>Success rate (%): {html.escape(name)}</h2>", matrix_html(matrix)]
    md += ["## Training curves", ""]
    body.append("<h2>Training curves</h2>")
    for name, kind, d in artifacts:
        curves = _read_curves(d / "curves.csv") if (d / "curves.csv").is_file() else {}
        if not curves:
            continue
        png = out / f"curves_{name}.png"
        plot_curves(f"{name} ({kind})", curves, png)
        md += [f"### `{name}` ({kind})", "", f"![{name}]({png.name})", ""]
        body += [f"<h3>{html.escape(name)} ({html.escape(kind)})</h3>", f'<img src="{png.name}">']
    (out / "report.md").write_text("\n".join(md) + "\n")
    (out / "report.html").write_text("<!doctype html><meta charset=utf-8><title>" + html.escape(title) +
                                     "</title><body>" + "\n".join(body) + "</body>")
    return out / "report.md"
