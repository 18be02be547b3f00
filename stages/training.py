"""The on-policy loop shared by expert training and fine-tuning, around rsl_rl's runner and algorithm (unmodified).

rsl_rl's `OnPolicyRunner.learn` has no per-iteration hook, so the same 20 lines live here with what a stage needs:
metrics and progress through `ctx`, an atomic resumable checkpoint every few iterations that also carries the
training curves, and torch on one thread while MuJoCo's threads step the batch (on 2 cores a second torch thread
fights the simulation's threads: 15.1 k against 11.4 k steps/s).
"""

from __future__ import annotations

import os
import time
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch


class EpisodeTracker:
    """Success S_L per terrain over the episodes that ended, from the env's `extras["episode_end"]`."""

    def __init__(self, terrain_names: list[str]):
        self.names = terrain_names
        self.clear()

    def clear(self) -> None:
        self.won = defaultdict(int)
        self.count = defaultdict(int)
        self.rows: list[np.ndarray] = []

    def add(self, extras: dict) -> None:
        end = extras.get("episode_end")
        if end is None or len(end["ids"]) == 0:
            return
        for t, s in zip(end["terrain"], end["success"]):
            self.count[self.names[t]] += 1
            self.won[self.names[t]] += int(s)

    def rates(self) -> dict[str, float]:
        return {n: self.won[n] / self.count[n] for n in self.names if self.count[n]}


# env log entries kept in the curves (per-step means over the iteration): each reward term, terminations, the
# shaping progress — what one reads to see *why* a skill does or does not learn.
_CURVE_LOGS = ("/reward/", "/episode/", "/curriculum/shaping")
PROGRESS_WINDOW = 10  # iterations the progress line's success is averaged over


def save_atomic(obj: Any, path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)  # a crash mid-write never leaves a truncated checkpoint


def policy_device(env) -> str:
    """Where policy, rollout storage and updates live: the GPU when the env's physics runs on one, else the CPU."""
    return "cuda" if getattr(env, "sim_device", "cpu") == "cuda" else "cpu"


def stage_threads(env_cfg, ctx):
    """The env config with MuJoCo's threads set to the stage's `threads:` (unless `env.nthread` is set): stages side by
    side then share the cores instead of each stepping on all of them. The batch is bit-identical at any count."""
    n = int(getattr(ctx, "num_threads", 0) or 0)
    return env_cfg.model_copy(update={"nthread": n}) if env_cfg.nthread == 0 and n > 0 else env_cfg


def physics(env) -> dict[str, str]:
    """The backend and device an artifact's env resolved to (its metadata; `registry show` prints them)."""
    return {"backend": getattr(env, "backend_name", "batch"), "device": getattr(env, "sim_device", "cpu")}


def resume(runner, path: Path, env=None) -> list[dict]:
    """Load a checkpoint if one exists; return the curve rows recorded so far. With `env`, its training state
    (curriculum rows, shaping progress) comes back too, so a resumed run does not restart on the easiest row.
    Tensors go to the runner's device, whichever device wrote the file."""
    if not path.exists():
        return []
    infos = runner.load(str(path), map_location=runner.device)
    if env is not None:
        state = torch.load(path, map_location="cpu", weights_only=False).get("env_state")
        if state:
            env.load_training_state(state)
    return list((infos or {}).get("curves", []))


def run_iterations(runner, env, total: int, ctx, checkpoint: Path, curves: list[dict], phase: str = "ppo",
                   update: Callable[[], tuple[dict, dict]] | None = None, checkpoint_every: int = 10,
                   extra_infos: dict | None = None) -> list[dict]:
    """Run PPO-style iterations from `runner.current_learning_iteration` up to `total`."""
    alg, device = runner.alg, runner.device
    update = update or alg.update
    tracker = EpisodeTracker(list(env.world.terrain_names))
    threads = max(1, getattr(ctx, "num_threads", 1))
    start_it = runner.current_learning_iteration or 0  # rsl_rl's runner starts at None; ours counts iterations
    if start_it == 0 and hasattr(env, "desynchronize"):
        env.desynchronize()
    obs = env.get_observations().to(device)
    alg.train_mode()
    nan_seen = 0.0  # the env's running count of simulations reset after diverging, at the last iteration's end
    for it in range(start_it, total):
        t0 = time.perf_counter()
        torch.set_num_threads(1)
        obs, rollout = _collect(runner, env, obs, tracker, nan_seen)
        t1 = time.perf_counter()
        torch.set_num_threads(threads)
        losses, _ = update()  # (mean losses, rsl_rl's logging statistics)
        row = _iteration_row(runner, env, phase, it, (t0, t1, time.perf_counter()), rollout, losses, nan_seen)
        nan_seen = rollout["nan_total"]
        rates = tracker.rates()
        row.update({f"success_{k}": v for k, v in rates.items()})
        if rates:
            row["success"] = float(np.mean(list(rates.values())))
        tracker.clear()
        curves.append(row)
        ctx.log_metrics({k: v for k, v in row.items() if isinstance(v, float)}, step=len(curves))
        # success over the last iterations: one iteration's few ended episodes make a noisy (or no) rate
        recent = recent_means(curves, "success", PROGRESS_WINDOW)
        ctx.progress(it + 1, total, steps_per_s=row["steps_per_s"], success=recent.get("success", float("nan")))
        runner.current_learning_iteration = it + 1
        if (it + 1) % checkpoint_every == 0 or it + 1 == total:
            save_checkpoint(runner, checkpoint, curves, extra_infos, env)
    return curves


def _collect(runner, env, obs, tracker: EpisodeTracker, nan_seen: float) -> tuple[Any, dict]:
    """One roll-out of `num_steps_per_env` steps into the algorithm's storage, and its returns: (the last
    observations, {"rewards_sum": summed mean step rewards (on the device: no host sync per step), "env_logs": the
    curve logs summed over the steps, "nan_total": the env's running count of diverged simulations})."""
    alg, device = runner.alg, runner.device
    rewards_sum = torch.zeros((), device=device)
    nan_total = nan_seen
    env_logs: dict[str, float | torch.Tensor] = defaultdict(float)
    with torch.inference_mode():
        for _ in range(runner.cfg["num_steps_per_env"]):
            actions = alg.act(obs)
            obs, rewards, dones, extras = env.step(actions)
            obs, rewards, dones = obs.to(device), rewards.to(device), dones.to(device)  # no-ops on one device
            alg.process_env_step(obs, rewards, dones, extras)
            tracker.add(extras)
            rewards_sum = rewards_sum + rewards.mean()
            log = extras.get("log", {})
            for k, v in log.items():  # floats and the env's 0-d tensors, summed where they are (no read a step)
                if k.startswith(_CURVE_LOGS) and (isinstance(v, float) or getattr(v, "ndim", None) == 0):
                    env_logs[k] = env_logs[k] + v
            nan_total = log.get("/sim/nan_resets", nan_total)
        alg.compute_returns(obs)
    return obs, {"rewards_sum": rewards_sum, "env_logs": env_logs, "nan_total": nan_total}


def _iteration_row(runner, env, phase: str, it: int, times: tuple[float, float, float], rollout: dict,
                   losses: dict, nan_seen: float) -> dict:
    """The iteration's curves row: rates from `times` (start, collected, updated), the roll-out's means, the
    losses, and the simulations reset after diverging in this iteration alone."""
    alg, n = runner.alg, runner.cfg["num_steps_per_env"]
    t0, t1, t2 = times
    steps = n * env.num_envs
    policy = alg.get_policy()
    row = {"phase": phase, "iteration": it, "steps_per_s": steps / (t2 - t0), "collect_steps_per_s": steps / (t1 - t0),
           "mean_step_reward": float(rollout["rewards_sum"]) / n, "mean_row": float(env.curriculum.rows.mean()),
           "learning_rate": float(getattr(alg, "learning_rate", 0.0)),
           "action_std": float(policy.output_std.detach().mean()) if hasattr(policy, "output_std") else 0.0}
    row.update({k.strip("/").replace("/", "_"): float(v) / n for k, v in rollout["env_logs"].items()})
    row.update({f"loss_{k}": float(v) for k, v in losses.items()})
    row["sim_nan_resets"] = float(rollout["nan_total"] - nan_seen)  # this iteration's: curves, MLflow
    return row


def save_checkpoint(runner, path: Path, curves: list[dict], extra_infos: dict | None = None, env=None) -> None:
    saved = runner.alg.save()
    saved["iter"] = runner.current_learning_iteration
    saved["infos"] = {"curves": curves, **(extra_infos or {})}
    if env is not None and hasattr(env, "training_state"):
        saved["env_state"] = env.training_state()
    save_atomic(saved, path)


def recent_means(curves: list[dict], prefix: str, window: int) -> dict[str, float]:
    """Mean of every `prefix*` curve column over the last `window` rows that have it (e.g. success per terrain)."""
    values: dict[str, list[float]] = defaultdict(list)
    for row in curves[-window:]:
        for k, v in row.items():
            if k.startswith(prefix) and isinstance(v, float) and np.isfinite(v):
                values[k].append(v)
    return {k: float(np.mean(v)) for k, v in values.items()}
