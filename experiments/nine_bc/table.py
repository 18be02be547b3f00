"""Record once, learn many times against DAgger alone, two seeds an arm: each arm's per-seed rates, the mean over
seeds with its 95 % interval (stratified bootstrap over seeds and roll-outs, stages/evaluate/stats.py) and the BC arm
against DAgger alone per terrain and on the IQM over the four terrains: against this pipeline's own DAgger-alone arm
(demo_gain's lr1e3 config run again, evaluated in the same call) and against demo_gain's lr1e3 arm. Reads this
experiment's store, and demo_gain's when given; without it (its store is not on every machine) demo_gain's counts are
those docs/results.md reports for it ("The demo's distillation: which lever keeps walking"; 40 roll-outs a cell):

    python experiments/nine_bc/table.py /tmp/nine_bc [/tmp/demo_gain]
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from experiments.demo_gain.table import TERRAINS, cells  # noqa: E402
from stages.evaluate.stats import Counts, Group, compare, summarize  # noqa: E402

# dg_lr1e3_s0 / _s1 on dg_evaluate as docs/results.md gives them: 38 / 42 / 32 / 0 % and 0 everywhere, of 40 each
# (15, 17 and 13 of 40 are the only counts that print as 38, 42 and 32)
DOCUMENTED = {"dg_lr1e3_s0@v1": {"walk": 15, "tables": 17, "stepping_stones": 13, "climb": 0},
              "dg_lr1e3_s1@v1": {t: 0 for t in TERRAINS}}
START, FORMER, AGAIN, BC = ("start (lt_distill_walk)", "DAgger alone (demo_gain's lr1e3, its store)",
                            "DAgger alone (the same config, run here)", "BC on the recording, then the same DAgger")


def main(home: Path, demo_gain: Path | None) -> None:
    found = cells(home, "nb_evaluate")
    if demo_gain is not None:
        found.update(cells(demo_gain, "dg_evaluate"))
    else:
        found.update({r: {t: Counts(k, 40) for t, k in c.items()} for r, c in DOCUMENTED.items()})
    refs = {START: ["nb_walk_student@v1"], FORMER: ["dg_lr1e3_s0@v1", "dg_lr1e3_s1@v1"],
            AGAIN: ["nb_dagger-s0@v1", "nb_dagger-s1@v1"], BC: ["nb_bc-s0@v1", "nb_bc-s1@v1"]}
    groups = {label: Group(label, {k: found[r] for k, r in enumerate(rs)}) for label, rs in refs.items()}
    rng = np.random.default_rng(0)
    print("| arm | " + " | ".join(TERRAINS) + " | IQM over the four |\n|---|" + "---:|" * (len(TERRAINS) + 1))
    for label, g in groups.items():
        s = summarize(g, TERRAINS, rng)
        several = len(s.per_seed) > 1
        row = [" / ".join(f"{100 * s.per_seed[k][t]:.0f}" for k in sorted(s.per_seed))
               + (f"; mean {s.mean[t].text(digits=0)}" if several else "") for t in TERRAINS]
        print(f"| {label} | " + " | ".join(row) + f" | {s.iqm.text(digits=0)} |")
    for b in (AGAIN, FORMER):
        for terrains in [[t] for t in TERRAINS] + [TERRAINS]:
            c = compare(groups[BC], groups[b], terrains, rng)
            what = terrains[0] if len(terrains) == 1 else "the IQM over the four"
            print(f"- BC against {b} on {what}: difference {c.difference.text(digits=0)} points, "
                  f"P(improvement) {c.improvement.text(1.0, 2)}; {c.verdict.split(' (')[0]}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]) if len(sys.argv) > 2 else None)
