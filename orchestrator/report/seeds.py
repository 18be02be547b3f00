"""The report's view of replicate groups (a pipeline's `replicates:` / `seeds:`): per evaluation, a matrix whose cells
are each group's mean over seeds with seeds × roll-outs and the 95 % interval (stages/evaluate/stats.py), a figure of
the per-terrain rates with those intervals and every seed's own rate, and the groups' training curves as the mean over
seeds with a band (the 95 % t-interval of that mean, scipy.stats.t)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.report.html import data_uri, esc, heat
from stages.evaluate.stats import Group, GroupSummary, matrix_counts, summarize
from stages.evaluate.trained import read_curves, terrain_success

SEED = 0  # the bootstrap's draws: a report rebuilt from the same artifacts shows the same intervals
CURVE_SMOOTH = 10


def evaluation_groups(path: Path, by_ref: dict[str, Any]) -> tuple[dict[str, Group], dict[str, list], list[str]]:
    """(group name -> stats.Group, group name -> its members' report artifacts, terrains) of the policies an
    evaluation directory holds that belong to a replicate group (`extra["group"]` of their report artifacts)."""
    counts = matrix_counts(path)
    terrains = list(dict.fromkeys(c["terrain"] for c in json.loads((path / "matrix.json").read_text())))
    groups: dict[str, Group] = {}
    members: dict[str, list] = {}
    for ref, cells in counts.items():
        art = by_ref.get(ref)
        name = art.extra.get("group") if art is not None else None
        if not name:
            continue
        g = groups.setdefault(name, Group(name, {}, ()))
        g.cells[int(art.extra.get("seed") or 0)] = cells
        g.expected = tuple(sorted(set(g.expected) | set(art.extra.get("group_seeds") or ())))
        members.setdefault(name, []).append(art)
    return groups, members, terrains


def _cell(s: GroupSummary, t: str) -> tuple[str, str]:
    """(markdown, html) of one group's cell: the mean, seeds × roll-outs, the interval."""
    if s.incomplete:
        return "incomplete", f'<td title="{esc(s.incomplete)}">incomplete</td>'
    e = s.mean[t]
    seeds = " ".join(f"{100 * r[t]:.0f}" for r in s.per_seed.values())
    md = f"{100 * e.value:.1f} ({100 * e.low:.0f}–{100 * e.high:.0f}) {s.shape[t]}"
    return md, (f'<td class=c style="background:{heat(100 * e.value)}" title="seeds: {esc(seeds)}">'
                f"{100 * e.value:.1f} <small>{esc(s.shape[t])}</small><br><small>{100 * e.low:.0f}–"
                f"{100 * e.high:.0f}</small></td>")


def group_tables(summaries: list[GroupSummary], terrains: list[str]) -> tuple[str, str]:
    """The groups' matrix as Markdown and HTML: terrains as rows, groups as columns, the IQM as the last row."""
    md = ["| Terrain | " + " | ".join(s.name for s in summaries) + " |", "|---|" + "---:|" * len(summaries)]
    rows = ["<tr><th>Terrain</th>" + "".join(f"<th>{esc(s.name)}</th>" for s in summaries) + "</tr>"]
    for t in terrains:
        cells = [_cell(s, t) for s in summaries]
        md.append(f"| `{t}` | " + " | ".join(c[0] for c in cells) + " |")
        rows.append(f"<tr><td class=t>{esc(t)}</td>" + "".join(c[1] for c in cells) + "</tr>")
    if len(terrains) > 1:
        iqm = [s.iqm for s in summaries]
        md.append("| IQM | " + " | ".join(f"{100 * e.value:.1f} ({100 * e.low:.0f}–{100 * e.high:.0f})" if e else
                                          "–" for e in iqm) + " |")
        rows.append("<tr class=sep><td class=t>IQM</td>" + "".join(
            f"<td>{100 * e.value:.1f}<br><small>{100 * e.low:.0f}–{100 * e.high:.0f}</small></td>" if e else
            "<td>–</td>" for e in iqm) + "</tr>")
    return "\n".join(md) + "\n", "<div class=wide><table class=matrix>" + "".join(rows) + "</table></div>"


def rates_figure(summaries: list[GroupSummary], terrains: list[str], png: Path) -> bool:
    """Per terrain, each complete group's mean with its interval as an error bar, its seeds as dots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [s for s in summaries if not s.incomplete]
    if not done:
        return False
    fig, ax = plt.subplots(figsize=(max(4.0, 1.1 * len(terrains) * max(1, len(done)) ** 0.5), 3.0))
    width = 0.8 / len(done)
    for i, s in enumerate(done):
        x = np.arange(len(terrains)) + (i - (len(done) - 1) / 2) * width
        mean = np.array([100 * s.mean[t].value for t in terrains])
        err = np.array([[mean[j] - 100 * s.mean[t].low, 100 * s.mean[t].high - mean[j]]
                        for j, t in enumerate(terrains)]).T
        line = ax.errorbar(x, mean, yerr=err, fmt="o", capsize=3, label=s.name, ms=5)
        for j, t in enumerate(terrains):
            seeds = [100 * r[t] for r in s.per_seed.values()]
            ax.scatter(np.full(len(seeds), x[j]) + width * 0.25, seeds, s=8, alpha=0.5, color=line[0].get_color())
    ax.set_xticks(range(len(terrains)), terrains, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("success (%), mean over seeds", fontsize=8)
    return _save(fig, ax, png)


def _save(fig, ax, png: Path) -> bool:
    """Both figures' percent axis, grid and legend, written to `png`."""
    import matplotlib.pyplot as plt

    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return True


def mean_band(runs: list[list[float]], window: int = CURVE_SMOOTH) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean, low, high) over seeds of smoothed curves cut to the shortest: the 95 % t-interval of the mean (a
    single seed: no band)."""
    from scipy import stats

    from orchestrator.report.media import smooth

    n = min(len(r) for r in runs)
    m = np.array([smooth(r[:n], window) for r in runs])
    mean = np.nanmean(m, axis=0)
    if len(runs) < 2:
        return mean, mean, mean
    half = stats.t.ppf(0.975, len(runs) - 1) * stats.sem(m, axis=0, nan_policy="omit")
    half = np.asarray(half, float)
    return mean, mean - half, mean + half


def curves_figure(name: str, members: list, png: Path) -> bool:
    """The training success per terrain of a group's seeds: mean over seeds, shaded by its 95 % interval."""
    per_seed = [terrain_success(read_curves(a.path / "curves.csv")) for a in members if
                (a.path / "curves.csv").is_file()]
    per_seed = [c for c in per_seed if c]
    if not per_seed:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.2, 2.8))
    for terrain in dict.fromkeys(t for c in per_seed for t in c):  # a seed's curves hold the terrains it met
        runs = [c[terrain] for c in per_seed if c.get(terrain)]
        mean, lo, hi = mean_band(runs)
        x = np.arange(len(mean))
        ax.plot(x, 100 * mean, lw=1.2, label=f"{terrain} ({len(runs)} seeds)")
        ax.fill_between(x, 100 * lo, 100 * hi, alpha=0.25)
    ax.set_title(name, fontsize=9)
    ax.set_xlabel("iteration", fontsize=8)
    ax.set_ylabel(f"training success (%), {CURVE_SMOOTH}-iteration mean", fontsize=8)
    return _save(fig, ax, png)


def seeds_section(art, by_ref: dict[str, Any], out: Path, md: list[str], body: list[str]) -> None:
    """The groups of an evaluation (nothing when it evaluated none): their matrix, rates figure and curves."""
    groups, members, terrains = evaluation_groups(art.path, by_ref)
    if not groups:
        return
    rng = np.random.default_rng(SEED)
    summaries = [summarize(g, terrains, rng) for g in groups.values()]
    caption = ("Each group's mean success over its seeds (%), seeds × roll-outs a seed, and under it the 95 % "
               "interval of a stratified bootstrap over seeds and roll-outs; the IQM pools every (seed, terrain) "
               "rate. A group missing a seed is incomplete: no mean over the seeds that finished. Hover a cell "
               "for each seed's rate.")
    table_md, table_html = group_tables(summaries, terrains)
    md += [f"### Over seeds: `{art.name}`", "", caption, "", table_md]
    body += [f"<h3>Over seeds: {esc(art.name)}</h3><p class=note>{esc(caption)}</p>", table_html]
    png = out / f"seeds_{art.name}.png"
    if rates_figure(summaries, terrains, png):
        md += [f"![per-terrain rates over seeds]({png.name})", ""]
        body.append(f'<img alt="per-terrain rates over seeds of {esc(art.name)}" src="{data_uri(png)}">')
    for name, arts in members.items():
        png = out / f"curves_group_{name}.png"
        if curves_figure(name, arts, png):
            md += [f"![training curves of {name} over seeds]({png.name})", ""]
            body.append(f'<img alt="training curves of {esc(name)} over seeds" src="{data_uri(png)}">')
