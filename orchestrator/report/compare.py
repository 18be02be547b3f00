"""A report's comparison of methods (a pipeline's `report.compare`), in the layout of the paper's figure "Comparison
of three skill combination methods": one row of panels per start (pre-trained, from scratch), one column per
terrain set; each method's mean success over its RL iterations, shaded from the set's worst to its best terrain.
Then, per evaluation, each method's and start's mean success over the terrains of each set.

The curves are the training curves the artifacts hold (each iteration's ended episodes on the curriculum rows, with
the policy's sampled actions), not the paper's separate evaluation during training; the tables are the evaluate
stages' (mean actions, fixed difficulty). Pre-training rows (DAgger towards the experts) are left out of the curves.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.report.media import smooth

RL_PHASES = ("critic_warmup", "ppo")


@dataclass(frozen=True)
class Comparison:
    """methods: method -> start -> (artifact name, artifact directory); sets: set name -> terrains."""

    methods: dict[str, dict[str, tuple[str, Path]]]
    sets: dict[str, list[str]]
    smooth: int = 5

    @property
    def starts(self) -> list[str]:
        return list(dict.fromkeys(s for arms in self.methods.values() for s in arms))


def rl_curves(path: Path) -> dict[str, np.ndarray]:
    """Terrain -> training success at each RL iteration (NaN where no episode of the terrain ended)."""
    if not (path / "curves.csv").is_file():
        return {}
    with open(path / "curves.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("phase") in RL_PHASES]
    if not rows:
        return {}
    return {k[len("success_"):]: np.array([float(r[k]) if r.get(k) not in (None, "") else math.nan for r in rows])
            for k in rows[0] if k.startswith("success_")}


def draw_figure(cmp: Comparison, png: Path) -> bool:
    """The figure as a PNG; False when no method has RL curves on any set's terrains (nothing drawn)."""
    curves = {(m, s): rl_curves(path) for m, arms in cmp.methods.items() for s, (_, path) in arms.items()}
    shown = [name for name, ts in cmp.sets.items() if any(t in c for c in curves.values() for t in ts)]
    if not shown:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    starts = cmp.starts
    fig, axes = plt.subplots(len(starts), len(shown), figsize=(4 * len(shown), 3 * len(starts)), sharey=True,
                             squeeze=False)
    for row, start in enumerate(starts):
        for col, name in enumerate(shown):
            ax = axes[row][col]
            drawn = 0
            for i, (method, arms) in enumerate(cmp.methods.items()):
                c = curves.get((method, start), {})
                per = [smooth(c[t], cmp.smooth) for t in cmp.sets[name] if t in c]
                if start not in arms or not per:
                    continue
                per = np.stack(per)
                x = np.arange(per.shape[1])
                color = f"C{i}"  # a method keeps its colour in every panel, whichever arms a start has
                with np.errstate(all="ignore"), warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # iterations where no episode of a set ended
                    ax.plot(x, np.nanmean(per, 0), label=method, color=color)
                    ax.fill_between(x, np.nanmin(per, 0), np.nanmax(per, 0), color=color, alpha=0.2)
                drawn += 1
            if not drawn:
                ax.text(0.5, 0.5, "not trained on", ha="center", va="center", transform=ax.transAxes, fontsize=8)
            ax.set_title(f"{name} ({start})", fontsize=9)
            ax.set_xlabel("RL iteration", fontsize=8)
            ax.set_ylim(-0.02, 1.02)
        axes[row][0].set_ylabel("training success")
    handles = {}
    for ax in axes.flat:  # one legend for the figure, every method in it
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    axes[0][0].legend(list(handles.values()), list(handles), fontsize=7)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return True


def set_rates(cmp: Comparison, evaluation: Path) -> list[tuple[str, str, list[float | None]]]:
    """(method, start, mean success of each set) from one evaluation's matrix; None where it did not evaluate the
    arm or any terrain of the set."""
    cells = json.loads((evaluation / "matrix.json").read_text())
    rates = {(c["policy"], c["terrain"]): c["success_rate"] for c in cells}
    labels = json.loads((evaluation / "config.json").read_text()).get("policies", {})
    label_of = {ref.split("@")[0]: label for label, ref in labels.items()}
    rows = []
    for method, arms in cmp.methods.items():
        for start, (name, _) in arms.items():
            label = label_of.get(name)
            means = []
            for ts in cmp.sets.values():
                found = [rates[(label, t)] for t in ts if (label, t) in rates]
                means.append(float(np.mean(found)) if found else None)
            rows.append((method, start, means))
    return rows


def tables_markdown(cmp: Comparison, evaluations: list[tuple[str, Path]]) -> list[str]:
    """One Markdown table per evaluation (name, directory): mean success (%) per method, start and set."""
    out = []
    for name, path in evaluations:
        out += [f"### `{name}`: mean success (%) over each terrain set", "",
                "| method | start | " + " | ".join(cmp.sets) + " |", "|---|---|" + "---:|" * len(cmp.sets)]
        for method, start, means in set_rates(cmp, path):
            out.append(f"| {method} | {start} | " + " | ".join("–" if m is None else f"{100 * m:.0f}" for m in means)
                       + " |")
        out.append("")
    return out


def tables_html(cmp: Comparison, evaluations: list[tuple[str, Path]]) -> list[str]:
    from orchestrator.report.html import esc

    out = []
    for name, path in evaluations:
        head = "".join(f"<th>{esc(s)}</th>" for s in cmp.sets)
        rows = [f"<tr><th>method</th><th>start</th>{head}</tr>"]
        for method, start, means in set_rates(cmp, path):
            rows.append(f"<tr><td class=t>{esc(method)}</td><td class=t>{esc(start)}</td>" + "".join(
                f"<td>{'–' if m is None else f'{100 * m:.0f}'}</td>" for m in means) + "</tr>")
        out += [f"<h3>{esc(name)}: mean success (%) over each terrain set</h3>", "<table>" + "".join(rows) +
                "</table>"]
    return out
