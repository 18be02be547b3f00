"""A training run's curves as a Markdown table, one row per block of iterations (the tables of experiments/results-history.md).

usage: python scripts/curve_table.py ARTIFACT_DIR [BLOCK]      (reads ARTIFACT_DIR/curves.csv; BLOCK default 100)
Per block: mean steps/s of the whole iteration, action std, reward per step, training success (episodes that
ended); at the block's end: the running success, the mean curriculum row and the shaping progress.
"""
import csv
import math
import sys
from pathlib import Path


def num(row: dict, key: str) -> float:
    try:
        return float(row.get(key) or "nan")
    except ValueError:
        return math.nan


def mean(rows: list[dict], key: str) -> float:
    vals = [v for r in rows if math.isfinite(v := num(r, key))]
    return sum(vals) / len(vals) if vals else math.nan


rows = list(csv.DictReader(open(Path(sys.argv[1]) / "curves.csv", newline="")))
block = int(sys.argv[2]) if len(sys.argv) > 2 else 100
print("| iterations | steps/s | std | reward | success | running success | row | shaping |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
for start in range(0, len(rows), block):
    b = rows[start:start + block]
    last = b[-1]
    print(f"| {start}–{start + len(b) - 1} | {mean(b, 'steps_per_s'):.0f} | {mean(b, 'action_std'):.2f} | "
          f"{mean(b, 'mean_step_reward'):.3f} | {mean(b, 'success'):.2f} | {num(last, 'episode_success_mean'):.2f} | "
          f"{num(last, 'mean_row'):.2f} | {num(last, 'curriculum_shaping_progress'):.2f} |")
