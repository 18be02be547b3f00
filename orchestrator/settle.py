"""`parkour pipeline run P --until-settled COMPARISON --max-seeds K`: run, judge the named comparison, and while its
interval still includes zero give both arms (and the replicated stages they pair with upstream) one more seed and run
again — the seeds already there are cached, so each round trains only the new seed — until it is settled, K seeds
are spent, or a stage fails."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from orchestrator.comparisons import pipeline_groups
from orchestrator.engine import Engine, RunReport
from orchestrator.errors import PipelineError
from orchestrator.expand import grown
from orchestrator.loader import load_pipeline
from registry.store import Registry


@dataclass
class Round:
    seeds: int  # seeds in each arm this round
    report: RunReport
    comparison: object  # stages.evaluate.stats.Comparison


def run_until_settled(path: Path, name: str, max_seeds: int, registry: Registry | None = None,
                      executor: str | None = None, display=None, seed: int = 0,
                      say: Callable[[str], None] = lambda text: None) -> list[Round]:
    """The rounds run; the last one's comparison says settled or not. `seed` seeds each round's bootstrap (the same
    draws every round: a verdict moves with the data, not with the resampling)."""
    from stages.evaluate.stats import compare

    registry = registry or Registry()
    pipeline = load_pipeline(path)
    if name not in pipeline.spec.comparisons:
        known = ", ".join(sorted(pipeline.spec.comparisons)) or "none"
        raise PipelineError(f"--until-settled: no comparison {name!r} (comparisons: {known})", str(path))
    spec = pipeline.spec.comparisons[name]
    rounds: list[Round] = []
    while True:
        report = Engine(pipeline, registry, display).run(executor=executor)
        a, b, terrains = pipeline_groups(pipeline, registry, name)
        n = max(len(pipeline.groups[spec.a]), len(pipeline.groups[spec.b]))
        result = compare(a, b, terrains, np.random.default_rng(seed))
        rounds.append(Round(n, report, result))
        say(f"{name}, {n} seed(s) an arm: {result.verdict}")
        if result.settled or not report.ok or n >= max_seeds:
            return rounds
        pipeline = load_pipeline(path, grown(pipeline.groups, pipeline.stages, [spec.a, spec.b], n + 1))
