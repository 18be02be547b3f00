"""The report over seeds (orchestrator/report/seeds.py): a group matrix with seeds × roll-outs and intervals, the
per-terrain figure, the curves as a mean with a band, and an incomplete group shown as such."""

from __future__ import annotations

import json

import numpy as np
import pytest

from orchestrator.report.build import ReportArtifact, write_report
from orchestrator.report.seeds import mean_band


def policy(tmp_path, name: str, group: str, seed: int, seeds, level: float) -> ReportArtifact:
    d = tmp_path / name
    d.mkdir()
    rows = ["iteration,success_walk,success_climb", *(f"{i},{level * i / 30:.3f},{level / 2:.3f}" for i in range(30))]
    (d / "curves.csv").write_text("\n".join(rows) + "\n")
    return ReportArtifact(name, "finetuned", d, f"{name}@v1", extra={"group": group, "seed": seed,
                                                                     "group_seeds": list(seeds)})


def test_report_shows_groups_over_seeds(tmp_path):
    good = [policy(tmp_path, f"good-s{k}", "good", k, range(3), 0.8 + 0.05 * k) for k in range(3)]
    half = [policy(tmp_path, f"half-s{k}", "half", k, range(3), 0.3) for k in range(2)]  # seed 2 failed
    ev = tmp_path / "evaluate"
    ev.mkdir()
    cells = [{"policy": p.name, "terrain": t, "success_rate": r, "episodes": 20}
             for p, rates in zip(good + half, [(0.9, 0.4), (0.8, 0.5), (0.95, 0.45), (0.3, 0.1), (0.35, 0.15)])
             for t, r in zip(("walk", "climb"), rates)]
    (ev / "matrix.json").write_text(json.dumps(cells))
    (ev / "config.json").write_text(json.dumps({"stage": {"episodes": 20}, "policies": {p.name: p.ref
                                                                                         for p in good + half}}))
    arts = [*good, *half, ReportArtifact("evaluate", "evaluation", ev, "evaluate@v1")]
    md = write_report(arts, tmp_path / "out", "seeds", media=False).read_text()
    section = md.split("### Over seeds: `evaluate`")[1]
    rows = {line.split("|")[1].strip(): line for line in section.splitlines() if line.startswith("| ")}
    assert "88.3 (" in rows["`walk`"] and "3×20" in rows["`walk`"]  # the mean of 90, 80, 95
    assert rows["`walk`"].rstrip(" |").endswith("incomplete")
    assert "IQM" in rows
    out = tmp_path / "out"
    assert (out / "seeds_evaluate.png").stat().st_size > 0 and (out / "curves_group_good.png").stat().st_size > 0
    html = (out / "report.html").read_text()
    assert "Over seeds: evaluate" in html and 'title="seeds: 90 80 95"' in html


def test_the_band_is_the_t_interval_of_the_mean_over_seeds():
    from scipy import stats

    runs = [[0.1, 0.2, 0.3, 0.4], [0.3, 0.4, 0.5, 0.6, 0.9], [0.2, 0.3, 0.4, 0.5]]
    mean, lo, hi = mean_band(runs, window=1)
    last = np.array([0.4, 0.6, 0.5])
    assert mean[-1] == pytest.approx(last.mean()) and len(mean) == 4
    half = stats.t.ppf(0.975, 2) * stats.sem(last)
    assert (lo[-1], hi[-1]) == pytest.approx((last.mean() - half, last.mean() + half))
