"""Success rate S_L of a policy on one terrain at a fixed difficulty, over N roll-outs.

Each env counts only its first k episodes (k * num_envs >= N): stopping at the first N ended episodes instead would
over-count failures, which end early.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import torch


class Policy(Protocol):
    def __call__(self, obs) -> torch.Tensor: ...

    def reset(self, dones: torch.Tensor) -> None: ...


def success_rate(policy: Policy, env, episodes: int, max_steps: int | None = None) -> tuple[float, int]:
    """Run until every env has finished its quota of episodes; return (rate, episodes counted)."""
    n = env.num_envs
    per_env = max(1, math.ceil(episodes / n))
    done_count = np.zeros(n, dtype=np.int64)
    wins = np.zeros(n, dtype=np.int64)
    obs = env.reset()
    policy.reset(torch.ones(n, dtype=torch.bool))
    limit = max_steps or per_env * int(env.max_episode_length) * 2 + 10
    with torch.inference_mode():
        for _ in range(limit):
            obs, _, dones, extras = env.step(policy(obs))
            policy.reset(dones)
            end = extras["episode_end"]
            ids = end["ids"]
            counted = done_count[ids] < per_env
            wins[ids[counted]] += end["success"][counted]
            done_count[ids] += 1
            if (done_count >= per_env).all():
                break
    total = int(np.minimum(done_count, per_env).sum())
    return (float(wins.sum()) / total if total else 0.0), total
