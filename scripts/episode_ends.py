"""Why a policy fails: how its episodes end on one terrain at one difficulty (fell, timed out far / close but
misaligned / at the target), with the final distance to the target.

usage: python scripts/episode_ends.py ARTIFACT_DIR TERRAIN DIFFICULTY [ENVS] [KEY=VALUE ...]   (EnvConfig overrides)
"""
import sys

import numpy as np
import torch
import yaml

from sim.config import EnvConfig
from sim.env import ParkourEnv
from sim.math import mat_yaw, wrap_angle
from stages.evaluate.policy import read_policy

art = read_policy(sys.argv[1])
terrain, difficulty = sys.argv[2], float(sys.argv[3])
n = int(sys.argv[4]) if len(sys.argv) > 4 else 64
overrides = {k: yaml.safe_load(v) for k, v in (a.split("=", 1) for a in sys.argv[5:])}
act = art.info.get("actuation") or {}
cfg = EnvConfig(num_envs=n, terrains={terrain: 1.0}, num_rows=1, difficulty_range=(difficulty, difficulty),
                curriculum=False, obs_groups=art.env_obs_groups(), nthread=1,
                pd_stiffness=act.get("pd_stiffness", 80.0), pd_damping=act.get("pd_damping", 2.0), **overrides)
env = ParkourEnv(cfg)
policy = art.build(env.get_observations())
obs, ended = env.reset(), np.zeros(n, bool)
rows = []
with torch.inference_mode():
    while not ended.all():
        prev = env.backend.state()
        target, heading_star, steps = env.target_pos.copy(), env.target_heading.copy(), env.episode_length_buf.numpy() + 1
        obs, _, dones, extras = env.step(policy(obs))
        for i in extras["episode_end"]["ids"]:
            if ended[i]:
                continue
            ended[i] = True
            dist = float(np.linalg.norm(prev.base_pos[i, :2] - target[i, :2]))
            dpsi = float(abs(wrap_angle(mat_yaw(prev.rot[i:i + 1])[0] - heading_star[i])))
            timeout = bool(extras["time_outs"][i])
            rows.append((timeout, bool(extras["episode_end"]["success"][np.flatnonzero(extras["episode_end"]["ids"] == i)[0]]),
                         dist, dpsi, steps[i] * env.dt))
t = np.array(rows, dtype=float)
fell, won = t[:, 0] == 0, t[:, 1] == 1
close = (t[:, 0] == 1) & ~won & (t[:, 2] < 0.25)
print(f"{art.name} on {terrain} @ {difficulty}: {n} episodes")
print(f"  success {won.mean():.1%}  fell {fell.mean():.1%} (mean at {t[fell, 4].mean() if fell.any() else 0:.1f} s)  "
      f"timeout close but heading off {close.mean():.1%}  timeout far {(~fell & ~won & ~close).mean():.1%}")
far = ~fell & ~won & ~close
if far.any():
    print(f"  timeout-far distance: median {np.median(t[far, 2]):.2f} m, quartiles {np.percentile(t[far, 2], [25, 75]).round(2)}")
print(f"  heading error at timeouts: median {np.median(t[~fell, 3]) if (~fell).any() else 0:.2f} rad")
