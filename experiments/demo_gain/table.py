"""The demo's distillation levers, two seeds an arm: each arm's per-seed rates, the mean over seeds with its 95 %
interval (stratified bootstrap over seeds and roll-outs, stages/evaluate/stats.py) and each arm against the demo's
former recipe (nine teachers at 1e-3). Reads the two stores the experiment's pipelines ran in:

    python experiments/demo_gain/table.py /tmp/demo_gain /tmp/demo_gain2
"""
import sys
from pathlib import Path

import numpy as np

from registry.store import Registry
from stages.evaluate.stats import Group, compare, matrix_counts, summarize

TERRAINS = ["walk", "tables", "stepping_stones", "climb"]
ARMS = {"start (lt_distill_walk)": ("dg_walk_student", None), "nine teachers, 1e-3 (the former demo)": ("dg_lr1e3", 2),
        "nine teachers, 3e-4": ("dg_lr3e4", 2), "nine teachers, walk 3 of 11 shares": ("dg_walk3", 2),
        "walk by its own teacher + tables": ("dgo_own_tables", 2)}


def cells(home: Path, evaluation: str) -> dict:
    rec = Registry(home).resolve(evaluation)
    return matrix_counts(Path(rec.path))


def main(first: Path, second: Path) -> None:
    found = {**cells(first, "dg_evaluate"), **cells(second, "dgo_evaluate")}
    rng = np.random.default_rng(0)
    groups = {}
    for label, (prefix, seeds) in ARMS.items():
        refs = [f"{prefix}@v1"] if seeds is None else [f"{prefix}_s{k}@v1" for k in range(seeds)]
        groups[label] = Group(label, {k: found[r] for k, r in enumerate(refs)})
    print("| arm | " + " | ".join(TERRAINS) + " |\n|---|" + "---:|" * len(TERRAINS))
    for label, g in groups.items():
        s = summarize(g, TERRAINS, rng)
        row = [" / ".join(f"{100 * s.per_seed[k][t]:.0f}" for k in sorted(s.per_seed))
               + (f"; mean {s.mean[t].text(digits=0)}" if len(s.per_seed) > 1 else "") for t in TERRAINS]
        print(f"| {label} | " + " | ".join(row) + " |")
    former = groups["nine teachers, 1e-3 (the former demo)"]
    for label, g in groups.items():
        if len(g.cells) > 1 and g is not former:
            for t in TERRAINS[:2]:
                c = compare(g, former, [t], rng)
                print(f"- {label} against the former demo on {t}: difference {c.difference.text(digits=0)} points, "
                      f"P(improvement) {c.improvement.text(digits=0)} %; {c.verdict.split(' (')[0]}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
