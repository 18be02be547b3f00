"""Statistics over seeds: a group of replicates is a set of seeds, each seed's cell a set of roll-outs.

Every interval is a percentile bootstrap (`scipy.stats.bootstrap`) stratified the way the data were made: the seeds
of each (group, terrain) stratum are resampled on their own, as rliable's stratified bootstrap does, and each
resampled seed's roll-outs are resampled too (a binomial draw at that seed's counts), so an interval carries both the
seed-to-seed spread and the finite roll-outs. Across terrains: the interquartile mean (`scipy.stats.trim_mean`, 25 %)
of every (seed, terrain) rate. Probability of improvement P(X_a > X_b) of a seed of `a` over one of `b`, per terrain
`scipy.stats.mannwhitneyu`'s U / (n_a n_b), averaged over terrains. A group missing a seed it declared is
incomplete: it gets no aggregate (an average over the seeds that finished would hide the failure).
"""

from __future__ import annotations

import inspect
import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
RESAMPLES = 4000
MIN_SEEDS = 2  # fewer seeds an arm say nothing about seed-to-seed spread: never "settled"
_RNG_KW = "rng" if "rng" in inspect.signature(stats.bootstrap).parameters else "random_state"  # scipy >= 1.15 / older


@dataclass(frozen=True)
class Counts:
    """One seed's roll-outs of one cell."""

    successes: int
    episodes: int


@dataclass
class Group:
    """A replicate group's evaluation: seed -> terrain -> counts; `expected` the seeds the pipeline declared,
    `failed` those of them without an artifact (failed, or not run yet)."""

    name: str
    cells: dict[int, dict[str, Counts]]
    expected: tuple[int, ...] = ()
    failed: tuple[int, ...] = ()

    def missing(self, terrains: list[str]) -> list[str]:
        """What keeps the group from an aggregate: declared seeds without an artifact, cells not evaluated."""
        out = [f"seed {s} ({'no artifact' if s in self.failed else 'not evaluated'})" for s in self.expected
               if s not in self.cells]
        out += [f"seed {s} on {t}" for s in sorted(self.cells) for t in terrains if t not in self.cells[s]]
        return out

    def counts(self, terrain: str) -> tuple[np.ndarray, np.ndarray]:
        seeds = sorted(self.cells)
        return (np.array([self.cells[s][terrain].successes for s in seeds]),
                np.array([self.cells[s][terrain].episodes for s in seeds]))

    def shape(self, terrain: str) -> str:
        """'3×20': seeds × roll-outs a seed ('3×(20–24)' when the seeds' roll-outs differ)."""
        _, n = self.counts(terrain)
        per = f"{n.min()}" if n.min() == n.max() else f"({n.min()}–{n.max()})"
        return f"{len(n)}×{per}"


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float
    high: float

    def text(self, scale: float = 100.0, digits: int = 1) -> str:
        return f"{scale * self.value:.{digits}f} ({scale * self.low:.{digits}f} to {scale * self.high:.{digits}f})"


def matrix_counts(path: Path, labels: dict[str, str] | None = None) -> dict[str, dict[str, Counts]]:
    """policy ref -> terrain -> Counts of an evaluation directory's matrix.json; `labels` (column label -> ref)
    defaults to its config.json's `policies`, a label without one stands for itself."""
    if not labels:
        try:
            labels = json.loads((path / "config.json").read_text()).get("policies", {})
        except (OSError, ValueError):
            labels = {}
    out: dict[str, dict[str, Counts]] = {}
    for cell in json.loads((path / "matrix.json").read_text()):
        n = int(cell["episodes"])
        out.setdefault(labels.get(cell["policy"], cell["policy"]), {})[cell["terrain"]] = \
            Counts(int(round(cell["success_rate"] * n)), n)
    return out


Strata = list[tuple[np.ndarray, np.ndarray]]  # (successes, episodes) per seed, one entry per stratum


def bootstrap_interval(strata: Strata, statistic: Callable[[list[np.ndarray]], np.ndarray],
                       rng: np.random.Generator, resamples: int = RESAMPLES,
                       confidence: float = CONFIDENCE) -> Estimate:
    """`statistic` (list of per-stratum rate arrays, seeds on the last axis -> values) at the observed rates, with
    its two-level stratified percentile bootstrap interval."""
    point = float(statistic([k / n for k, n in strata]))
    # a one-seed stratum twice: resampling its seeds keeps that seed, its roll-outs are still resampled
    data = tuple(np.arange(len(k)) if len(k) > 1 else np.zeros(2, int) for k, _ in strata)

    def resampled(*idx: np.ndarray, axis: int = -1) -> np.ndarray:
        rates = []
        for (k, n), ix in zip(strata, idx):
            ix = ix if len(k) > 1 else ix[..., :1]  # the padding's second copy is not a second seed
            rates.append(rng.binomial(n[ix], k[ix] / n[ix]) / n[ix])
        return statistic(rates)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # degenerate strata (every roll-out a success) are fine here
        res = stats.bootstrap(data, resampled, n_resamples=resamples, vectorized=True, paired=False,
                              method="percentile", confidence_level=confidence, **{_RNG_KW: rng})
    ci = res.confidence_interval
    return Estimate(point, float(ci.low), float(ci.high))


def _mean(rates: list[np.ndarray]) -> np.ndarray:
    return rates[0].mean(axis=-1)


def iqm(rates: list[np.ndarray]) -> np.ndarray:
    """Interquartile mean of every (seed, terrain) rate pooled (rliable's IQM)."""
    return stats.trim_mean(np.concatenate(rates, axis=-1), 0.25, axis=-1)


def _aggregate(terrains: int) -> Callable[[list[np.ndarray]], np.ndarray]:
    return _mean if terrains == 1 else iqm


def improvement(a: list[np.ndarray], b: list[np.ndarray]) -> np.ndarray:
    """P(X_a > X_b) + P(X_a = X_b) / 2 for a seed of each, per terrain (Mann-Whitney U), averaged over terrains."""
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for x, y in zip(a, b):
            u = stats.mannwhitneyu(x, y, axis=-1, method="asymptotic").statistic
            out.append(np.asarray(u) / (x.shape[-1] * y.shape[-1]))
    return np.mean(out, axis=0)


@dataclass
class GroupSummary:
    """What an evaluation says of one group: each seed's rate per terrain, the mean over seeds with its interval,
    the IQM across terrains; `incomplete` names what is missing (then no aggregate)."""

    name: str
    terrains: list[str]
    per_seed: dict[int, dict[str, float]] = field(default_factory=dict)
    mean: dict[str, Estimate] = field(default_factory=dict)
    shape: dict[str, str] = field(default_factory=dict)
    iqm: Estimate | None = None
    incomplete: str = ""


def summarize(group: Group, terrains: list[str], rng: np.random.Generator, resamples: int = RESAMPLES
              ) -> GroupSummary:
    out = GroupSummary(group.name, list(terrains))
    out.per_seed = {s: {t: c.successes / c.episodes for t, c in cells.items() if t in terrains}
                    for s, cells in sorted(group.cells.items())}
    missing = group.missing(terrains)
    if missing:
        out.incomplete = f"incomplete: {', '.join(missing)}"
        return out
    strata = [group.counts(t) for t in terrains]
    for t, s in zip(terrains, strata):
        out.mean[t] = bootstrap_interval([s], _mean, rng, resamples)
        out.shape[t] = group.shape(t)
    if len(terrains) > 1:
        out.iqm = bootstrap_interval(strata, iqm, rng, resamples)
    return out


@dataclass
class Comparison:
    """`a` against `b` on `terrains`: the difference of the aggregates (mean on one terrain, IQM on several) and the
    probability of improvement, each with its interval, and whether that settles it."""

    a: str
    b: str
    terrains: list[str]
    difference: Estimate | None = None
    improvement: Estimate | None = None
    seeds: tuple[int, int] = (0, 0)
    settled: bool = False
    verdict: str = ""

    def to_json(self) -> dict:
        est = lambda e: None if e is None else {"value": e.value, "low": e.low, "high": e.high}  # noqa: E731
        return {"a": self.a, "b": self.b, "terrains": self.terrains, "difference": est(self.difference),
                "probability_of_improvement": est(self.improvement), "seeds": list(self.seeds),
                "settled": self.settled, "verdict": self.verdict}


def compare(a: Group, b: Group, terrains: list[str], rng: np.random.Generator, resamples: int = RESAMPLES
            ) -> Comparison:
    out = Comparison(a.name, b.name, list(terrains), seeds=(len(a.cells), len(b.cells)))
    gaps = [f"{g.name} {m}" for g in (a, b) for m in g.missing(terrains)]
    if gaps:
        out.verdict = f"not settled: incomplete ({', '.join(gaps)})"
        return out
    sa, sb = [a.counts(t) for t in terrains], [b.counts(t) for t in terrains]
    agg, m = _aggregate(len(terrains)), len(terrains)
    out.difference = bootstrap_interval(sa + sb, lambda r: agg(r[:m]) - agg(r[m:]), rng, resamples)
    out.improvement = bootstrap_interval(sa + sb, lambda r: improvement(r[:m], r[m:]), rng, resamples)
    what = terrains[0] if m == 1 else f"the IQM over {m} terrains"
    d = out.difference
    text = (f"{a.name} − {b.name} on {what}: {d.text()} points; P({a.name} > {b.name}) = "
            f"{out.improvement.text(1.0, 2)}")
    few = min(out.seeds) < MIN_SEEDS
    out.settled = not few and (d.low > 0 or d.high < 0)
    if out.settled:
        better = a.name if d.value > 0 else b.name
        out.verdict = f"settled: {better} is better ({text}; the 95 % interval excludes 0)"
    elif few:
        out.verdict = f"not settled: {min(out.seeds)} seed(s) in an arm, at least {MIN_SEEDS} needed ({text})"
    else:
        out.verdict = f"not settled: the 95 % interval includes 0 ({text}); more seeds or roll-outs needed"
    return out
