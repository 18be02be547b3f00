"""Success rate S_L over N roll-outs: of one policy on an env, or of several policies sharing one env in slices.

Each env counts only its first k episodes (k * envs >= N): stopping at the first N ended episodes instead would
over-count failures, which end early.

Several policies that read the same observation groups can share one simulation: policy i acts on the contiguous
slice of envs [i * m, (i + 1) * m) (m = num_envs / P); the env is stepped with the concatenated actions and episodes
are counted per slice. One env step then serves P policies, so the per-step Python and physics overheads are paid
once. A slice that has its quota stops calling its policy (its envs get zero actions and are no longer counted);
stepping ends when every slice has its quota.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Protocol, Sequence

import numpy as np
import torch


class Policy(Protocol):
    def __call__(self, obs) -> torch.Tensor: ...

    def reset(self, dones: torch.Tensor) -> None: ...


@dataclass(frozen=True)
class SliceResult:
    success_rate: float  # in [0, 1]
    episodes: int  # episodes counted (k per env)
    steps: int  # env steps until this slice had its quota
    successes: int = 0
    per_env: tuple[int, ...] = ()  # episodes each env of the slice counted (which courses: `courses.CoursePlan`)


def quota(episodes: int, envs: int) -> int:
    """Episodes each of `envs` envs counts so that together they count at least `episodes`."""
    return max(1, math.ceil(episodes / envs))


class Cancelled(Exception):
    """`cancel()` turned true: another part of the evaluation failed or was interrupted."""


def success_rates(policies: Sequence[Policy], env, episodes: int, max_steps: int | None = None,
                  cancel: Callable[[], bool] | None = None) -> list[SliceResult]:
    """Run `policies` side by side on `env` (policy i on the i-th of P equal slices) until every slice has its quota
    of `episodes`; one result per policy. The env is reset first (the caller seeds it)."""
    p = len(policies)
    n = env.num_envs
    if p == 0 or n % p:
        raise ValueError(f"{n} envs cannot be split into {p} equal policy slices")
    m = n // p
    bounds = [(i * m, (i + 1) * m) for i in range(p)]
    per_env = quota(episodes, m)
    done_count = np.zeros(n, dtype=np.int64)
    wins = np.zeros(n, dtype=np.int64)
    finished_at = [0] * p
    active = list(range(p))
    obs = env.reset()
    limit = max_steps or per_env * int(env.max_episode_length) * 2 + 10
    zeros = torch.zeros(m, env.num_actions)
    with torch.inference_mode():  # a policy's hidden state from an earlier run is an inference tensor
        for policy in policies:
            policy.reset(torch.ones(m, dtype=torch.bool))
        for step in range(1, limit + 1):
            if cancel is not None and cancel():
                raise Cancelled("evaluation cancelled")
            if p == 1:
                actions = policies[0](obs)
            else:
                actions = torch.cat([policies[i](obs[a:b]) if i in active else zeros
                                     for i, (a, b) in enumerate(bounds)])
            obs, _, dones, extras = env.step(actions)
            for i in active:
                a, b = bounds[i]
                policies[i].reset(dones[a:b])
            end = extras["episode_end"]
            ids = end["ids"]
            counted = done_count[ids] < per_env
            wins[ids[counted]] += end["success"][counted]
            done_count[ids] += 1
            if ids.size:
                for i in list(active):
                    a, b = bounds[i]
                    if (done_count[a:b] >= per_env).all():
                        active.remove(i)
                        finished_at[i] = step
            if not active:
                break
    results = []
    for i, (a, b) in enumerate(bounds):
        counted = np.minimum(done_count[a:b], per_env)
        total, won = int(counted.sum()), int(wins[a:b].sum())
        results.append(SliceResult(won / total if total else 0.0, total, finished_at[i] or limit, won,
                                   tuple(int(c) for c in counted)))
    return results


def success_rate(policy: Policy, env, episodes: int, max_steps: int | None = None) -> tuple[float, int]:
    """Run until every env has finished its quota of episodes; return (rate, episodes counted)."""
    r = success_rates([policy], env, episodes, max_steps)[0]
    return r.success_rate, r.episodes
