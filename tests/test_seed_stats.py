"""Statistics over seeds (stages/evaluate/stats.py) on synthetic groups whose answers are known: the intervals
against scipy's own bootstrap, IQM and probability of improvement against scipy's estimators, settled or not."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from stages.evaluate.stats import Counts, Group, bootstrap_interval, compare, improvement, iqm, summarize


def group(name: str, rates: dict[str, list[float]], episodes: int = 20, expected=None) -> Group:
    """A group whose seed k succeeded rates[terrain][k] of `episodes` roll-outs on each terrain."""
    seeds = range(len(next(iter(rates.values()))))
    cells = {s: {t: Counts(int(round(r[s] * episodes)), episodes) for t, r in rates.items()} for s in seeds}
    return Group(name, cells, tuple(expected if expected is not None else seeds))


def test_one_seed_interval_is_scipys_bootstrap_of_its_roll_outs():
    k, n = np.array([30]), np.array([100])
    ours = bootstrap_interval([(k, n)], lambda r: r[0].mean(-1), np.random.default_rng(0), resamples=9999)
    outcomes = np.r_[np.ones(30), np.zeros(70)]
    theirs = sps.bootstrap((outcomes,), np.mean, n_resamples=9999, method="percentile",
                           rng=np.random.default_rng(1)).confidence_interval
    assert ours.value == 0.3
    assert ours.low == pytest.approx(theirs.low, abs=0.015) and ours.high == pytest.approx(theirs.high, abs=0.015)


def test_many_roll_outs_interval_is_scipys_bootstrap_over_seeds():
    """With 10^6 roll-outs a seed the roll-out level vanishes: what is left is the bootstrap over seeds."""
    rates = np.array([0.2, 0.35, 0.5, 0.55, 0.8, 0.9])
    n = np.full(len(rates), 10**6)
    ours = bootstrap_interval([((rates * n).astype(int), n)], lambda r: r[0].mean(-1), np.random.default_rng(0),
                              resamples=9999)
    theirs = sps.bootstrap((rates,), np.mean, n_resamples=9999, method="percentile",
                           rng=np.random.default_rng(1)).confidence_interval
    assert ours.low == pytest.approx(theirs.low, abs=0.015) and ours.high == pytest.approx(theirs.high, abs=0.015)


def test_the_interval_widens_with_the_seed_spread():
    rng = np.random.default_rng(0)
    tight = summarize(group("a", {"walk": [0.5, 0.5, 0.5, 0.5]}), ["walk"], rng).mean["walk"]
    wide = summarize(group("a", {"walk": [0.1, 0.9, 0.2, 0.8]}), ["walk"], rng).mean["walk"]
    assert tight.value == wide.value == 0.5
    assert wide.high - wide.low > 1.5 * (tight.high - tight.low)


def test_iqm_and_improvement_are_scipys_estimators():
    a = [np.array([0.1, 0.4, 0.9]), np.array([0.2, 0.3, 0.5])]
    assert iqm(a) == pytest.approx(sps.trim_mean(np.r_[a[0], a[1]], 0.25))
    b = [np.array([0.1, 0.2, 0.3]), np.array([0.2, 0.6, 0.1])]
    u = [sps.mannwhitneyu(x, y).statistic / 9 for x, y in zip(a, b)]
    assert improvement(a, b) == pytest.approx(np.mean(u))


def test_a_group_summary_reports_each_seed_the_mean_and_the_iqm():
    g = group("a", {"walk": [0.9, 0.75, 0.95], "climb": [0.25, 0.4, 0.1]})
    s = summarize(g, ["walk", "climb"], np.random.default_rng(0))
    assert s.per_seed[1] == {"walk": 0.75, "climb": 0.4}
    assert s.mean["walk"].value == pytest.approx(0.8667, abs=1e-4) and s.shape["walk"] == "3×20"
    assert s.mean["walk"].low < s.mean["walk"].value < s.mean["walk"].high
    assert s.iqm.value == pytest.approx(sps.trim_mean([0.9, 0.75, 0.95, 0.25, 0.4, 0.1], 0.25))


def test_compare_says_settled_on_an_obvious_difference_and_not_on_noise():
    rng = np.random.default_rng(0)
    good = group("good", {"walk": [0.9, 0.85, 0.95]})
    bad = group("bad", {"walk": [0.1, 0.2, 0.15]})
    clear = compare(good, bad, ["walk"], rng)
    assert clear.settled and clear.verdict.startswith("settled: good is better")
    assert clear.difference.low > 0 and clear.improvement.value == 1.0
    reverse = compare(bad, good, ["walk"], rng)
    assert reverse.settled and reverse.verdict.startswith("settled: good is better") and reverse.difference.high < 0
    noise_a = group("a", {"walk": [0.5, 0.7, 0.4]})
    noise_b = group("b", {"walk": [0.6, 0.45, 0.55]})
    noisy = compare(noise_a, noise_b, ["walk"], rng)
    assert not noisy.settled and noisy.verdict.startswith("not settled: the 95 % interval includes 0")
    assert noisy.difference.low < 0 < noisy.difference.high


def test_one_seed_an_arm_is_never_settled():
    result = compare(group("a", {"walk": [1.0]}), group("b", {"walk": [0.0]}), ["walk"], np.random.default_rng(0))
    assert not result.settled and "at least 2 needed" in result.verdict


def test_a_group_missing_a_declared_seed_gets_no_aggregate():
    g = group("a", {"walk": [0.9, 0.8]}, expected=(0, 1, 2))
    s = summarize(g, ["walk"], np.random.default_rng(0))
    assert s.incomplete == "incomplete: seed 2 (not evaluated)" and not s.mean
    assert s.per_seed == {0: {"walk": 0.9}, 1: {"walk": 0.8}}  # what finished is still shown, seed by seed
    result = compare(g, group("b", {"walk": [0.1, 0.1, 0.1]}), ["walk"], np.random.default_rng(0))
    assert not result.settled and result.difference is None and "incomplete" in result.verdict
