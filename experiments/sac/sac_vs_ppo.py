"""SAC against PPO for the walk expert from scratch, at equal wall time: rsl-rl-lib 6.1's SAC (FlashSAC-style:
categorical twin critics, reward normalisation) and the expert stage's PPO, each on the env, reward and robot of
experiments/laptop_walk's `expert_walk` stage, each running for the same minutes. Run the arms side by side at one
thread each, so that all of them see the same machine:

    python experiments/sac/sac_vs_ppo.py ppo MINUTES OUT.jsonl [SEED [EPOCHS]] &
    python experiments/sac/sac_vs_ppo.py sac MINUTES OUT.jsonl [SEED]
    python experiments/sac/sac_vs_ppo.py summary OUT.jsonl...      (a Markdown table of the arms over wall time)

OUT.jsonl gets one line per iteration (wall minutes, env steps, mean step reward, training success, curriculum row).
EPOCHS sets the PPO arm's learning epochs (the stage's 4 by default; the arm is named ppo_eN then). The arms share
the PPO stage's iteration loop (`stages.training.run_iterations`), its asymmetric observations (actor: proprio,
command, elevation map; critic: the paper's privileged set) and its symmetry augmentation.
"""
import json
import sys
import tempfile
import time
from pathlib import Path

import torch

from orchestrator.context import WorkerContext
from orchestrator.loader import load_pipeline
from sim.env import ParkourEnv
from sim.layout import CRITIC_OBS, EXPERT_OBS
from stages.rl_config import MIRROR_FUNC, cpu_has_bf16, expert_ppo_cfg
from stages.training import run_iterations

PIPELINE = Path(__file__).parents[1] / "laptop_walk" / "pipeline.yaml"
SAC_STEPS_PER_ENV = 8  # 2048 transitions per iteration at 256 envs
# FlashSAC's categorical critics and reward normalisation; sizes for one CPU core (its GPU defaults: 16 updates of
# 2048 samples). Independent Gaussian noise and actions in [-1, 1] (joint offsets of +-0.5 rad): with FlashSAC's held
# noise and [-2, 2] the robots fell about once a second and the reward did not move in 14 minutes (2026-12-20).
SAC = {
    "class_name": "SAC", "num_updates": 8, "batch_size": 1024, "num_return_steps": 3, "gamma": 0.99, "tau": 0.01,
    "actor_update_interval": 2, "num_warmup_transitions": 20_000, "replay_buffer_capacity": 1_000_000,
    "critic_loss_type": "categorical", "num_bins": 101, "reward_normalization": True, "exploration_type": "gaussian",
    "init_alpha": 0.01, "target_entropy_std": 0.15,
}


class TaskEnd:
    """The env as SAC reads it: an episode ends when its command's time t* is up, and t* is observed (the command
    group), so every end is the task's end, not a truncation: no time-outs, and the returned observations stand in
    for the final ones (terminal transitions do not bootstrap)."""

    def __init__(self, env: ParkourEnv):
        self.env = env

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step(self, actions):
        obs, rewards, dones, extras = self.env.step(actions)
        return obs, rewards, dones, {**extras, "time_outs": torch.zeros_like(dones), "final_obs": obs}


def sac_cfg(hidden: list[int]) -> dict:
    mlp = {"hidden_dims": list(hidden), "activation": "elu", "obs_normalization": True}
    return {"num_steps_per_env": SAC_STEPS_PER_ENV, "save_interval": 50, "multi_gpu": None,
            "obs_groups": {"actor": list(EXPERT_OBS), "critic": list(CRITIC_OBS)},
            "algorithm": {**SAC, "use_mixed_precision": cpu_has_bf16(),
                          "symmetry_cfg": {"data_augmentation_func": MIRROR_FUNC, "use_data_augmentation": True,
                                           "use_mirror_loss": False, "mirror_loss_coeff": 0.0}},
            "actor": {"class_name": "MLPModel", **mlp, "distribution_cfg": {
                "class_name": "SquashedGaussianDistribution", "init_std": 0.5, "action_range": (-1.0, 1.0)}},
            "critic": {"class_name": "QMLPModel", **mlp}}


class Log(WorkerContext):
    """A stage context that writes each iteration's learning figures as one JSON line."""

    def __init__(self, out: Path, arm: str, steps_per_iteration: int):
        super().__init__(Path(tempfile.mkdtemp()), {}, 1)
        self.out, self.arm, self.steps = out, arm, steps_per_iteration
        self.t0 = time.monotonic()

    def log_metrics(self, metrics, step):
        row = {"arm": self.arm, "iteration": step, "minutes": round((time.monotonic() - self.t0) / 60, 3),
               "env_steps": step * self.steps, "steps_per_s": round(metrics["steps_per_s"]),
               "mean_step_reward": round(metrics["mean_step_reward"], 5), "row": round(metrics["mean_row"], 3),
               "success": metrics.get("success")}
        with self.out.open("a") as f:
            f.write(json.dumps(row) + "\n")


def main(arm: str, minutes: float, out: Path, seed: int, epochs: int | None = None) -> None:
    from rsl_rl.runners import OffPolicyRunner, OnPolicyRunner

    cfg = load_pipeline(PIPELINE).stages["expert_walk"].config.model_copy(update={"seed": seed})
    if epochs is not None:
        cfg = cfg.model_copy(update={"ppo": cfg.ppo.model_copy(update={"num_learning_epochs": epochs})})
        arm = f"{arm}_e{epochs}"
    torch.manual_seed(seed)
    torch.set_num_threads(1)
    env = ParkourEnv(cfg.env_config().model_copy(update={"nthread": 1}))
    if arm.startswith("ppo"):
        runner, steps = OnPolicyRunner(env, expert_ppo_cfg(cfg.ppo), log_dir=None), cfg.ppo.num_steps_per_env
    else:
        env = TaskEnd(env)
        runner, steps = OffPolicyRunner(env, sac_cfg(cfg.ppo.actor_hidden_dims), log_dir=None), SAC_STEPS_PER_ENV
    ctx = Log(out, arm, steps * env.num_envs)
    curves: list[dict] = []
    while time.monotonic() - ctx.t0 < 60 * minutes:
        curves = run_iterations(runner, env, (runner.current_learning_iteration or 0) + 1, ctx,
                                ctx.checkpoint_path(), curves, checkpoint_every=10 ** 9)


def summary(paths: list[Path], at_minutes=(5, 10, 20, 30, 45), window: int = 10) -> str:
    """Each run (named by its file) at each wall time: env steps so far, and means over its last `window` iterations."""
    lines = ["| run | minutes | env steps | mean step reward | curriculum row | training success |",
             "|---|---:|---:|---:|---:|---:|"]
    for path in paths:
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        for m in (m for m in at_minutes if rows[-1]["minutes"] >= m - 0.5):  # the times the run lasted to
            upto = [r for r in rows if r["minutes"] <= m]
            last = upto[-window:]
            succ = [r["success"] for r in last if r["success"] is not None]
            reward, row = (sum(r[k] for r in last) / len(last) for k in ("mean_step_reward", "row"))
            lines.append(f"| {path.stem} | {m} | {upto[-1]['env_steps']:,} | {reward:.4f} | {row:.2f} | "
                         f"{sum(succ) / len(succ) if succ else float('nan'):.2f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "summary":
        sys.exit(print(summary([Path(a) for a in sys.argv[2:]])))
    if len(sys.argv) < 4 or sys.argv[1] not in ("ppo", "sac"):
        sys.exit(__doc__)
    main(sys.argv[1], float(sys.argv[2]), Path(sys.argv[3]), int(sys.argv[4]) if len(sys.argv) > 4 else 0,
         int(sys.argv[5]) if len(sys.argv) > 5 and sys.argv[1] == "ppo" else None)
