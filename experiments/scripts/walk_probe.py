"""Probe: bare PPO on `walk` with the paper's rewards, printing one JSON line per iteration.

usage: python experiments/scripts/walk_probe.py NUM_ENVS MOVE_TO_TARGET_WEIGHT JOINT_VEL_TERMINATION(0|1) MINUTES
Used for the early learning runs in experiments/results-history.md; the expert stage (`parkour stage run expert`) is the real path.
"""
import sys, time, json, torch, numpy as np
from rsl_rl.runners import OnPolicyRunner
from sim.config import EnvConfig, RewardConfig, PAPER_REWARDS
from sim.env import ParkourEnv
from sim.layout import EXPERT_OBS, CRITIC_OBS
torch.manual_seed(0)
N = int(sys.argv[1]) if len(sys.argv) > 1 else 256
w = dict(PAPER_REWARDS); w["move_to_target"] = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
jvt = sys.argv[3] == "1" if len(sys.argv) > 3 else True
env = ParkourEnv(EnvConfig(num_envs=N, terrains={"walk": 1.0}, num_rows=10, rewards=RewardConfig(weights=w),
                           joint_velocity_termination=jvt, obs_groups=tuple(dict.fromkeys(EXPERT_OBS + CRITIC_OBS + ("terrain_id",)))))
cfg = {
  "num_steps_per_env": 24, "save_interval": 1000, "obs_groups": {"actor": list(EXPERT_OBS), "critic": list(CRITIC_OBS)},
  "algorithm": {"class_name": "PPO", "learning_rate": 1e-3, "schedule": "adaptive", "desired_kl": 0.01, "num_learning_epochs": 5,
                "num_mini_batches": 4, "clip_param": 0.2, "gamma": 0.99, "lam": 0.95, "value_loss_coef": 1.0, "entropy_coef": 0.005,
                "max_grad_norm": 1.0},
  "actor": {"class_name": "MLPModel", "hidden_dims": [256, 128, 64], "activation": "elu", "obs_normalization": True,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.6}},
  "critic": {"class_name": "MLPModel", "hidden_dims": [256, 128, 64], "activation": "elu", "obs_normalization": True},
  "multi_gpu": None,
}
runner = OnPolicyRunner(env, cfg, log_dir=None)
obs = env.get_observations()
alg = runner.alg
alg.train_mode()
t_start = time.time()
from collections import defaultdict
for it in range(100000):
    t0 = time.time(); won = cnt = 0; rs = 0.0; term = 0.0; logs = defaultdict(float)
    torch.set_num_threads(1)
    with torch.inference_mode():
        for _ in range(24):
            a = alg.act(obs); obs, r, d, ex = env.step(a); alg.process_env_step(obs, r, d, ex)
            e = ex["episode_end"]; won += int(e["success"].sum()); cnt += len(e["ids"]); rs += float(r.mean())
            term += ex["log"]["/episode/termination_rate"]
            for k, v in ex["log"].items():
                if k.startswith("/reward/"): logs[k[8:]] += float(v)
        alg.compute_returns(obs)
    torch.set_num_threads(2)
    loss = alg.update()
    el = time.time() - t_start
    print(json.dumps({"it": it, "min": round(el/60, 2), "sps": round(24*N/(time.time()-t0)), "rew": round(rs, 3), "succ": round(won/max(cnt,1), 3),
          "n_end": cnt, "term": round(term/24, 4), "row": round(float(env.curriculum.rows.mean()), 2), "std": round(float(alg.get_policy().output_std.mean()), 3),
          "top": {k: round(v, 3) for k, v in sorted(logs.items(), key=lambda kv: -abs(kv[1]))[:5]}}), flush=True)
    if el > 60 * float(sys.argv[4] if len(sys.argv) > 4 else 25): break
