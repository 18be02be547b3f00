"""The Table-3 matrix run: per terrain, one env per observation-group set, its policies side by side in slices.

Experts (elevation maps) share one env per terrain, students (depth) another. Every policy gets its own contiguous
slice of `envs_per_policy` envs (`rollout.success_rates`); when the slices of a set do not fit in `max_envs`, the set
runs in turns on the same env, reseeded in place before each turn.

What is identical across policies (same seed): the world (its tiles, all at the cell's difficulty), the course of
every roll-out (`courses.CoursePlan`: roll-out e of a cell runs on course e), and, across turns on one env, every
random draw of the turn (pushes, observation and depth noise) and the per-env domain randomization (drawn once when
the env is built). What is not identical across slices of one turn: the draws themselves, since one generator
serves all envs in env order (slice 2's noise is other numbers than slice 1's, from the same distributions), and
the friction / mass / motor strength of their envs. Rates are therefore comparable in distribution, not roll-out
by roll-out, and a cell can move when its neighbours change (another policy ends its episodes at other steps, so
later draws differ).
`max_envs: <num_envs>` runs every policy in its own turn, on the same envs from the same seed: its cells then do not
depend on what else is evaluated, at the price of the shared steps.

An env computes only the observation groups its policies read (no critic groups: the scan's ray casts would be
paid for nothing). Groups run `workers` at a time in threads: the simulation, the ray casts and torch release the GIL,
so an expert and a student group overlap on two cores; every group has its own env and generator, so the rates do
not depend on the interleaving (the roll-outs draw nothing from torch's generator: the policies are deterministic).

Finished cells are appended to `cells.jsonl` in the work directory (`cells.CellStore`); a restarted stage skips them.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import torch

from sim.config import EnvConfig
from stages.evaluate.cells import CellRecord, CellStore
from stages.evaluate.config import EvaluateConfig
from stages.evaluate.courses import CoursePlan
from stages.rollout import success_rates
from stages.training import policy_device


@dataclass(frozen=True)
class EvalPolicy:
    """One matrix column: the artifact reference, its label, and the policy checkpoint (`policy.PolicyArtifact`)."""

    ref: str
    label: str
    artifact: Any  # has .obs_groups and .build(obs, what) -> a `rollout.Policy`


def make_env(cfg: EnvConfig):
    from sim.env import ParkourEnv

    return ParkourEnv(cfg)


def reseed(env, seed: int) -> None:
    """Restart the env's random stream in place (its sensors hold the same Generator object), then reset it."""
    env.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
    torch.manual_seed(seed)
    env.common_step = 0  # pushes come at the same episode times in every turn
    env.reset()


def turns(items: list, per_turn: int) -> list[list]:
    """Split into the fewest turns of at most `per_turn`, as equal as possible (fewer distinct env sizes)."""
    k = -(-len(items) // per_turn)
    sizes = [len(items) // k + (i < len(items) % k) for i in range(k)]
    starts = np.cumsum([0, *sizes])
    return [items[a:b] for a, b in zip(starts[:-1], starts[1:])]


def obs_sets(policies: list[EvalPolicy]) -> dict[tuple[str, ...], list[EvalPolicy]]:
    """Policies grouped by the observation groups they read (experts, students), in input order."""
    sets: dict[tuple[str, ...], list[EvalPolicy]] = {}
    for p in policies:
        sets.setdefault(tuple(p.artifact.obs_groups), []).append(p)
    return sets


ProgressFn = Callable[[int, int, dict[str, float]], None]  # (cells done, cells in all, fields)
CellFn = Callable[[EvalPolicy, str, CellRecord], None]


class _Matrix:
    """Shared state of one matrix run; `group` runs one (terrain, observation set) group, possibly in a thread."""

    def __init__(self, cfg: EvaluateConfig, store: CellStore, results: dict, total: int, nthread: int | None,
                 on_cell: CellFn | None, progress: ProgressFn | None, env_factory: Callable[[EnvConfig], Any]):
        self.cfg, self.store, self.results, self.total = cfg, store, results, total
        self.nthread, self.on_cell, self.progress, self.env_factory = nthread, on_cell, progress, env_factory
        self.lock = threading.Lock()  # cells file, results, ctx callbacks
        self.cancelled = threading.Event()
        self.t0, self.counted = time.monotonic(), 0

    def group(self, terrain: str, groups: tuple[str, ...], todo: list[EvalPolicy]) -> None:
        cfg, m = self.cfg, self.cfg.envs_per_policy
        env = None
        for turn in turns(todo, cfg.policies_per_env):
            if env is None or env.num_envs != m * len(turn):
                env = None  # free the previous simulation first
                env = self.env_factory(cfg.env_config(terrain, groups, m * len(turn), self.nthread))
            obs = env.get_observations()[:m]
            seeds = [cfg.seed + i if cfg.actions == "sampled" else None for i in range(len(turn))]
            built = [p.artifact.build(obs, f"policy {p.ref}", getattr(env, "actuation", None), s,
                                      device=policy_device(env)) for p, s in zip(turn, seeds)]
            # episode n of slice env j -> course n * m + j, from the reseed's reset on (so that nothing of the
            # previous turn's courses is left in the env), counted again from the roll-outs' own reset
            env.course_plan = plan = CoursePlan.for_env(env, m)
            reseed(env, cfg.seed)
            plan.restart()
            found = success_rates(built, env, cfg.episodes, cancel=self.cancelled.is_set)
            with self.lock:
                for p, r in zip(turn, found):
                    rec = CellRecord(p.ref, terrain, cfg.difficulty_of(terrain), cfg.episodes, r.success_rate,
                                     r.episodes, r.successes, plan.distinct(r.per_env))
                    self.store.add(rec)
                    self.results[(p.ref, terrain)] = rec
                    self.counted += r.episodes
                    if self.on_cell:
                        self.on_cell(p, terrain, rec)
                if self.progress:  # after every turn: cells done / total
                    done = list(self.results.values())
                    self.progress(len(done), self.total, {
                        "success": float(np.mean([c.success_rate for c in done])),
                        "episodes_per_s": self.counted / max(time.monotonic() - self.t0, 1e-9)})


def evaluate_matrix(cfg: EvaluateConfig, policies: list[EvalPolicy], store: CellStore, *, threads: int = 1,
                    on_cell: CellFn | None = None, progress: ProgressFn | None = None,
                    env_factory: Callable[[EnvConfig], Any] | None = None) -> dict[tuple[str, str], CellRecord]:
    """Every (policy, terrain) cell not yet in `store`; returns all cells keyed by (ref, terrain).

    Groups run `cfg.workers` at a time (threads: MuJoCo, Embree and torch release the GIL, so an expert and a student
    simulation overlap on two cores), sharing `threads` MuJoCo threads; each turn's cells are stored when it ends."""
    n_eps = cfg.episodes
    results = {(p.ref, t): rec for p in policies for t in cfg.terrains
               if (rec := store.get(p.ref, t, cfg.difficulty_of(t), n_eps))}
    jobs = [(t, groups, todo) for t in cfg.terrains for groups, members in obs_sets(policies).items()
            if (todo := [p for p in members if (p.ref, t) not in results])]
    # longest first: a depth student's step costs about twice an expert's, and the cheap expert groups then fill
    # the other worker's gaps at the end instead of a last student group running alone on one core
    jobs.sort(key=lambda job: ("depth" not in job[1], -len(job[2])))
    workers = max(1, min(cfg.workers, len(jobs)))
    nthread = max(1, threads // workers)  # env.nthread, when set, wins (EvaluateConfig.env_config)
    run = _Matrix(cfg, store, results, len(policies) * len(cfg.terrains), nthread, on_cell, progress,
                  env_factory or make_env)
    torch_threads = torch.get_num_threads()
    torch.set_num_threads(1)  # torch threads fight the simulation's threads during roll-outs (design notes §4)
    try:
        if workers == 1:
            for job in jobs:
                run.group(*job)
        else:
            with ThreadPoolExecutor(workers, thread_name_prefix="parkour-eval") as pool:
                futures = [pool.submit(run.group, *job) for job in jobs]
                try:
                    for f in as_completed(futures):
                        f.result()
                except BaseException:  # an error or Ctrl-C: the other groups stop at their next step
                    run.cancelled.set()
                    for f in futures:
                        f.cancel()
                    raise
    finally:
        torch.set_num_threads(torch_threads)
    return results
