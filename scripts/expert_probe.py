"""Probe an expert config for a few minutes, one JSON line per PPO iteration (reward terms, success, curriculum).

usage: python scripts/expert_probe.py CONFIG.yaml MINUTES [RESULT.pt] [THREADS]
CONFIG.yaml is an expert stage config (the `config:` of a pipeline's expert entry). This is the tuning loop behind
experiments/results-history.md: the same env, PPO config and iteration loop as `parkour stage run expert`, without the registry.
"""
import json
import sys
import tempfile
import time
from pathlib import Path

import torch
import yaml
from rsl_rl.runners import OnPolicyRunner

from orchestrator.context import WorkerContext
from sim.env import ParkourEnv
from stages.expert.config import ExpertConfig
from stages.rl_config import expert_ppo_cfg
from stages.training import run_iterations, save_checkpoint


class PrintContext(WorkerContext):
    """A stage context that also prints each iteration's metrics as one JSON line."""

    def __init__(self, workdir: Path):
        super().__init__(workdir, {}, int(sys.argv[4]) if len(sys.argv) > 4 else 2)
        self.t0 = time.monotonic()

    def log_metrics(self, metrics, step):
        super().log_metrics(metrics, step)
        top = {k: round(v, 3) for k, v in metrics.items() if k.startswith(("reward_", "episode_", "success"))}
        print(json.dumps({"it": step, "min": round((time.monotonic() - self.t0) / 60, 2),
                          "sps": round(metrics["steps_per_s"]), "collect_sps": round(metrics["collect_steps_per_s"]),
                          "row": round(metrics["mean_row"], 2), "std": round(metrics["action_std"], 3),
                          "lr": metrics["learning_rate"], "reward": round(metrics["mean_step_reward"], 4), **top}),
              flush=True)


def main() -> None:
    cfg = ExpertConfig(**yaml.safe_load(Path(sys.argv[1]).read_text()))
    minutes = float(sys.argv[2])
    torch.manual_seed(cfg.seed)
    env = ParkourEnv(cfg.env_config())
    runner = OnPolicyRunner(env, expert_ppo_cfg(cfg.ppo), log_dir=None)
    ctx = PrintContext(Path(tempfile.mkdtemp()))
    curves: list[dict] = []
    while time.monotonic() - ctx.t0 < 60 * minutes and (runner.current_learning_iteration or 0) < cfg.iterations:
        curves = run_iterations(runner, env, (runner.current_learning_iteration or 0) + 1, ctx, ctx.checkpoint_path(),
                                curves, checkpoint_every=10 ** 9)
    if len(sys.argv) > 3:
        save_checkpoint(runner, Path(sys.argv[3]), curves)


if __name__ == "__main__":
    main()
