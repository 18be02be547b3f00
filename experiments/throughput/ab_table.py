"""The learning A/B's table from a store's registered experts: curriculum row at iterations 30 / 40 / 50 / 60 and
after MINUTES of training (from the curves' steps/s: the same wall time for every arm), training success over the
last 10 iterations and training minutes, one row per stage, then each arm's mean over its seeds (a stage named
ARM_sSEED). Stores are given as directories (the seeds of an A/B may have run in several), stages by name.

    python experiments/throughput/ab_table.py STORE [STORE ...] [STAGE ...]   (default: every expert stage)
"""
import csv
import json
import re
import sys
from collections import defaultdict
from pathlib import Path

from registry import Registry

AT = (30, 40, 50, 60)
MINUTES = 6.0


def summary(path: Path) -> dict:
    rows = [r for r in csv.DictReader((path / "curves.csv").open()) if r["phase"] == "ppo"]
    stage = json.loads((path / "config.json").read_text())["stage"]
    steps = stage["num_envs"] * stage["ppo"]["num_steps_per_env"]
    by_it = {int(r["iteration"]) + 1: float(r["mean_row"]) for r in rows}
    elapsed, within = 0.0, []
    for r in rows:
        elapsed += steps / float(r["steps_per_s"]) / 60
        if elapsed <= MINUTES:
            within.append(r)
    return {"rows": [by_it.get(k, float("nan")) for k in AT], "row_last": by_it.get(AT[-1], float("nan")),
            "iterations": len(rows), "minutes": elapsed, "success": mean_success(rows),
            "at_minutes": float(within[-1]["mean_row"]) if within else float("nan"),
            "success_at": mean_success(within)}


def mean_success(rows: list[dict]) -> float:
    """Training success over the last 10 iterations of `rows`."""
    last = rows[-10:]
    return sum(float(r["success"]) for r in last) / max(1, len(last))


def main(args: list[str]) -> None:
    homes, stages = [a for a in args if Path(a).is_dir()], [a for a in args if not Path(a).is_dir()]
    found = {r.stage_id: Path(r.path) for home in homes for r in Registry(Path(home)).index.list()
             if r.kind == "expert" and r.stage_id}
    stages = stages or sorted(found)
    print(f"| stage | row at {' / '.join(map(str, AT))} | training success | row, success at {MINUTES:g} min | "
          "iterations | minutes |\n|---|---|---:|---:|---:|---:|")
    arms = defaultdict(list)
    for name in stages:
        if name not in found:
            sys.exit(f"no registered expert stage {name!r}; found {sorted(found)}")
        s = summary(found[name])
        arms[re.sub(r"_s\d+$", "", name)].append(s)
        print(f"| `{name}` | {' / '.join(f'{r:.2f}' for r in s['rows'])} | {s['success']:.2f} | "
              f"{s['at_minutes']:.2f}, {s['success_at']:.2f} | {s['iterations']} | {s['minutes']:.1f} |")
    print(f"\n| arm | seeds | row at {AT[-1]} | training success | row at {MINUTES:g} min | "
          f"success at {MINUTES:g} min |\n|---|---:|---|---|---|---|")
    for arm, ss in arms.items():
        keys = ("row_last", "success", "at_minutes", "success_at")
        print(f"| `{arm}` | {len(ss)} | " + " | ".join(spread([s[k] for s in ss]) for k in keys) + " |")


def spread(values: list[float]) -> str:
    """mean (min-max)"""
    return f"{sum(values) / len(values):.2f} ({min(values):.2f}-{max(values):.2f})"


if __name__ == "__main__":
    main(sys.argv[1:])
