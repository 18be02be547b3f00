"""The paper's figure "Comparison of three skill combination methods" from a run of pipelines/baselines.yaml: one row
per start (pre-trained, from scratch), one column per terrain set (expert terrains, new terrains, gap-climb); each
method's mean success over the RL iterations, shaded from the worst to the best terrain type of the set. Then the
evaluations' success per method and set, as a Markdown table.

The curves are the training curves the registry holds (each iteration's ended episodes on the curriculum rows, with
the policy's sampled actions), not the paper's separate evaluation during training; the table is the evaluate
stages' (mean actions, fixed difficulty).

usage: PARKOUR_HOME=... python scripts/baselines_plot.py pipelines/baselines.yaml [OUT_DIR] [SMOOTH]
"""
from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import warnings

import numpy as np

RL_PHASES = ("critic_warmup", "ppo")
METHODS = {  # method -> start -> the stages whose RL curves it is
    "distill + fine-tune": {"pre-trained": "finetune", "from scratch": "rl_scratch"},
    "hierarchical": {"pre-trained": "hier_pre", "from scratch": "hier_scratch"},
    "VAE": {"pre-trained": "vae_pre", "from scratch": "vae_scratch"},
}
SETS = {"expert terrains": ["walk", "climb", "jump"], "new terrains": ["parkour_line"], "gap-climb": ["gap_climb"],
        "unseen": ["climb_down_stones"]}
CURVE_SETS = ("expert terrains", "new terrains", "gap-climb")  # the unseen terrain is in no training mix


def rl_curves(path: Path) -> dict[str, np.ndarray]:
    with open(path / "curves.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("phase") in RL_PHASES]

    def col(key: str) -> np.ndarray:
        return np.array([float(r[key]) if r.get(key) not in (None, "") else math.nan for r in rows])

    return {t: col(f"success_{t}") for t in sorted({t for ts in SETS.values() for t in ts})
            if rows and f"success_{t}" in rows[0]}


def smooth(x: np.ndarray, window: int) -> np.ndarray:
    out = np.full_like(x, np.nan)
    for i in range(len(x)):
        part = x[max(0, i - window + 1):i + 1]
        part = part[np.isfinite(part)]
        if part.size:
            out[i] = part.mean()
    return out


def draw_figure(arts: dict[str, Path], png: Path, window: int = 5) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    starts = ("pre-trained", "from scratch")
    fig, axes = plt.subplots(2, len(CURVE_SETS), figsize=(4 * len(CURVE_SETS), 6), sharey=True, squeeze=False)
    for row, start in enumerate(starts):
        for col, name in enumerate(CURVE_SETS):
            ax = axes[row][col]
            for method, arms in METHODS.items():
                curves = rl_curves(arts[arms[start]])
                per = [smooth(curves[t], window) for t in SETS[name] if t in curves]
                if not per:
                    continue
                per = np.stack(per)
                x = np.arange(per.shape[1])
                with np.errstate(all="ignore"), warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # iterations where no episode of a set ended
                    line = ax.plot(x, np.nanmean(per, 0), label=method)[0]
                    ax.fill_between(x, np.nanmin(per, 0), np.nanmax(per, 0), color=line.get_color(), alpha=0.2)
            ax.set_title(f"{name} ({start})", fontsize=9)
            ax.set_xlabel("RL iteration", fontsize=8)
            ax.set_ylim(-0.02, 1.02)
        axes[row][0].set_ylabel("training success")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=90)
    plt.close(fig)


def evaluation_table(pipeline, arts: dict[str, Path]) -> str:
    """Per evaluate stage: each method's and start's mean success (%) over the terrains of each set."""
    lines = []
    for sid in [s for s, st in pipeline.stages.items() if st.kind == "evaluate"]:
        matrix = json.loads((arts[sid] / "matrix.json").read_text())
        rates = {(c["policy"], c["terrain"]): c["success_rate"] for c in matrix}
        labels = json.loads((arts[sid] / "config.json").read_text())["policies"]
        by_name = {ref.split("@")[0]: label for label, ref in labels.items()}
        lines += [f"### {sid}", "", "| method | start | " + " | ".join(SETS) + " |", "|---|---|" + "---|" * len(SETS)]
        for method, arms in METHODS.items():
            for start, stage in arms.items():
                label = by_name[pipeline.stages[stage].artifact_name]
                cells = [np.mean([rates[(label, t)] for t in ts]) for ts in SETS.values()]
                lines.append(f"| {method} | {start} | " + " | ".join(f"{100 * c:.0f}" for c in cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    from orchestrator.loader import load_pipeline
    from registry import Registry

    pipeline = load_pipeline(sys.argv[1])
    out = Path(sys.argv[2] if len(sys.argv) > 2 else "reports/baselines")
    window = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    reg = Registry()
    arts = {sid: Path(reg.resolve(f"{s.artifact_name}@latest").path) for sid, s in pipeline.stages.items()}
    draw_figure(arts, out / "skill_combination.png", window)
    table = evaluation_table(pipeline, arts)
    (out / "skill_combination.md").write_text(table)
    print(table)
    print(f"figure: {out / 'skill_combination.png'}")


if __name__ == "__main__":
    main()
