"""`parkour compare A B [--terrain T]`: two replicate groups on one evaluation — each seed's rate, each group's mean
over seeds and IQM over terrains with intervals, their difference and probability of improvement, and whether that
settles it (stages/evaluate/stats.py)."""

from __future__ import annotations

from typing import Optional

import typer

from orchestrator.clitools import fail, print_json


def _summary_lines(summary, terrains: list[str]) -> list[str]:
    if summary.incomplete:
        return [f"  {summary.name}: {summary.incomplete} (no aggregate over the seeds that finished)"]
    out = []
    for t in terrains:
        seeds = " ".join(f"{100 * rates[t]:.0f}" for rates in summary.per_seed.values() if t in rates)
        out.append(f"  {summary.name} on {t}: {summary.mean[t].text()} %, {summary.shape[t]} seeds × roll-outs "
                   f"(seeds: {seeds})")
    if summary.iqm is not None:
        out.append(f"  {summary.name}, IQM over {len(terrains)} terrains: {summary.iqm.text()} %")
    return out


def evaluation_group_lines(registry, rec) -> list[str]:
    """`registry show` of an evaluation: the groups among its policies, summarized (none: no lines)."""
    from pathlib import Path

    import numpy as np

    from orchestrator.comparisons import evaluation_terrains, registry_groups_of
    from stages.evaluate.stats import summarize

    groups = registry_groups_of(registry, rec)
    if not groups:
        return []
    terrains = evaluation_terrains(Path(rec.path))
    rng = np.random.default_rng(0)
    out = ["  over seeds (success in %, 95 % intervals):"]
    for g in groups:
        out += ["  " + line for line in _summary_lines(summarize(g, terrains, rng), terrains)]
    return out


def compare_cmd(a: str = typer.Argument(..., metavar="A", help="A replicate group (its registered name without "
                                        "the seed, e.g. smoke_finetune-learning_rate_1e-4) or one artifact name."),
                b: str = typer.Argument(..., metavar="B", help="The group to compare it with."),
                terrain: Optional[list[str]] = typer.Option(None, "--terrain", help="Judge on this terrain (repeat: "
                                                            "the IQM over them); default: every terrain evaluated."),
                evaluation: Optional[str] = typer.Option(None, "--evaluation", help="The evaluation artifact "
                                                         "(default: the newest that holds both groups)."),
                seed: int = typer.Option(0, "--seed", help="Seeds the bootstrap's draws."),
                resamples: int = typer.Option(4000, "--resamples", min=100, help="Bootstrap resamples."),
                as_json: bool = typer.Option(False, "--json", help="Machine-readable output.")) -> None:
    """Difference and probability of improvement of A over B, each with a 95 % interval (stratified bootstrap over
    seeds and roll-outs), and whether the comparison is settled."""
    import numpy as np

    from orchestrator.comparisons import registry_groups
    from registry import Registry, RegistryError
    from stages.evaluate.stats import compare, summarize

    registry = Registry()
    try:
        ga, gb, evaluated, ref = registry_groups(registry, a, b, evaluation)
    except (RegistryError, ValueError, LookupError) as e:
        fail(str(e.args[0] if isinstance(e, LookupError) else e))
    terrains = list(terrain or evaluated)
    unknown = [t for t in terrains if t not in evaluated]
    if unknown:
        fail(f"--terrain {unknown[0]}: {ref} evaluated {', '.join(evaluated)}")
    rng = np.random.default_rng(seed)
    sa, sb = (summarize(g, terrains, rng, resamples) for g in (ga, gb))
    result = compare(ga, gb, terrains, rng, resamples)
    if as_json:
        print_json({"evaluation": ref, **result.to_json(),
                    "groups": {s.name: {"per_seed": s.per_seed, "incomplete": s.incomplete,
                                        "mean": {t: vars(e) for t, e in s.mean.items()},
                                        "iqm": vars(s.iqm) if s.iqm else None} for s in (sa, sb)}})
        return
    typer.echo(f"{a} vs {b} on {', '.join(terrains)} ({ref}): success in %, 95 % intervals")
    for s in (sa, sb):
        for line in _summary_lines(s, terrains):
            typer.echo(line)
    typer.echo(result.verdict)


def register_top_level(root: typer.Typer) -> None:
    root.command("compare")(compare_cmd)
