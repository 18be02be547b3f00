"""Finding (b) from this experiment's store: the nine-teacher foundation's seeds on the nine terrains at the working
difficulty, the mean over seeds with its 95 % interval (stratified bootstrap over seeds and roll-outs,
stages/evaluate/stats.py), the start, and each terrain's expert judged the same way in the same store (the
`judge_<terrain>` stages: 24 roll-outs, each policy alone on 24 envs, the same courses), with the 80 % mark:

    python experiments/nine_foundation/table.py /tmp/nine_foundation [EVALUATION] [STAGE]

EVALUATION (default nf_evaluate) and STAGE (default nf_foundation) name a later sitting's evaluation and stage; for
one, the table is followed by its comparison with the first sitting, seed for seed.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from experiments.demo_gain.table import cells  # noqa: E402
from stages.evaluate.stats import Counts, Group, compare, summarize  # noqa: E402

EXPERT_OF = {"walk": "lt_expert_walk_window_fixed", "climb": "lt_expert_climb", "climb_down": "lt_expert_climb_down11",
             "jump": "lt_expert_jump6", "tables": "lt_expert_tables2", "rock_pile": "lt_expert_rock_pile9",
             "low_wall": "lt_expert_low_wall16", "beams": "lt_expert_beams3", "stepping_stones": "lt_expert_stones7"}
TERRAINS = list(EXPERT_OF)


def judged_experts(home: Path) -> dict[str, Counts]:
    """Each terrain's expert on its own terrain, from this store's `judge_<terrain>` evaluations."""
    out = {}
    for t in TERRAINS:
        (counts,) = cells(home, f"nf_judge_{t}").values()
        out[t] = counts[t]
    return out


def main(home: Path, evaluation: str = "nf_evaluate", stage: str = "nf_foundation") -> None:
    found = cells(home, evaluation)
    seeds = sorted(r for r in found if r.startswith(f"{stage}-s"))
    start = next(r for r in found if r.startswith("nf_student_start"))
    experts = judged_experts(home)
    rng = np.random.default_rng(0)
    foundation = Group("foundation", {k: found[r] for k, r in enumerate(seeds)})
    s = summarize(foundation, TERRAINS, rng)
    print(f"seeds: {', '.join(seeds)}; start: {start}\n")
    print("| terrain | expert | 80 % of it | start | foundation, per seed | mean over seeds (95 %) "
          "| mean ÷ expert |\n|---|---:|---:|---:|---:|---:|---:|")
    reached = 0
    for t in TERRAINS:
        e = experts[t].successes / experts[t].episodes
        mean = s.mean[t]
        ratio = mean.value / e if e else float("nan")
        reached += ratio >= 0.8
        per_seed = " / ".join(f"{100 * s.per_seed[k][t]:.0f}" for k in sorted(s.per_seed))
        at_start = found[start][t].successes / found[start][t].episodes
        print(f"| {t} | {100 * e:.0f} | {80 * e:.0f} | {100 * at_start:.0f} | {per_seed} | {mean.text(digits=0)} "
              f"| {ratio:.2f} |")
    # the start's IQM is a point (one policy): its own generator leaves the foundation's draws as they were
    start_iqm = summarize(Group("start", {0: found[start]}), TERRAINS, np.random.default_rng(1)).iqm.value
    print(f"| IQM over the nine | | | {100 * start_iqm:.0f} | | {s.iqm.text(digits=0)} | |")
    print(f"\nterrains where the mean over seeds reaches 80 % of the expert: {reached} of {len(TERRAINS)}")
    c = compare(foundation, Group("start", {0: found[start]}), TERRAINS, rng)
    print(f"against the start, IQM over the nine: {c.difference.text(digits=0)} points, "
          f"P(improvement) {c.improvement.text(1.0, 2)}; {c.verdict.split(' (')[0]}")
    if evaluation != "nf_evaluate":  # a later sitting against the first, seed for seed
        first = cells(home, "nf_evaluate")
        earlier = Group("first sitting", {k: first[f"nf_foundation-s{k}@v1"] for k in range(len(seeds))})
        rng = np.random.default_rng(0)
        for terrains in [TERRAINS] + [[t] for t in TERRAINS]:
            c = compare(foundation, earlier, terrains, rng)
            what = "IQM over the nine" if len(terrains) > 1 else terrains[0]
            print(f"against the first sitting, {what}: {c.difference.text(digits=0)} points, "
                  f"P(improvement) {c.improvement.text(1.0, 2)}; {c.verdict.split(' (')[0]}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), *sys.argv[2:4])
