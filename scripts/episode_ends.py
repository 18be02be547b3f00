"""Why a policy fails: how its episodes end on one terrain at one difficulty (fell, timed out far / close but
misaligned / at the target), with the final distance to the target.

usage: python scripts/episode_ends.py ARTIFACT_DIR TERRAIN DIFFICULTY [ENVS] [KEY=VALUE ...]   (EnvConfig overrides;
PD gains and terminations default to the policy's training config, as in `parkour evaluate`)
"""
import sys

import numpy as np
import torch
import yaml

from sim.math import mat_yaw, wrap_angle
from stages.evaluate.video import single_policy_env
from terrains.tile import TILE_SIZE

terrain, difficulty = sys.argv[2], float(sys.argv[3])
n = int(sys.argv[4]) if len(sys.argv) > 4 else 64
overrides = {k: yaml.safe_load(v) for k, v in (a.split("=", 1) for a in sys.argv[5:])}
# the evaluation's env (one row, no curriculum, no rewards) under what the policy was trained with
art, env, policy = single_policy_env(sys.argv[1], terrain, difficulty, n, overrides=overrides)
obs, ended = env.reset(), np.zeros(n, bool)
# (timed out, success, final distance, heading error, time, x, height, pose error, speed) of each first episode
rows = []
with torch.inference_mode():
    while not ended.all():
        # the last state before the step that ends an episode (the env resets ended envs inside step)
        prev, target, heading_star = env._state.numpy(), env.target_pos.cpu().numpy(), env.target_heading.cpu().numpy()
        steps = env.episode_length_buf.cpu().numpy() + 1
        obs, _, dones, extras = env.step(policy(obs))
        end = extras["episode_end"]
        for i, won in zip(end["ids"], end["success"]):
            if ended[i]:
                continue
            ended[i] = True
            dist = float(np.linalg.norm(prev.base_pos[i, :2] - target[i, :2]))
            dpsi = float(abs(wrap_angle(mat_yaw(prev.rot[i:i + 1])[0] - heading_star[i])))
            r, c = env.world.locate(prev.base_pos[i, :2])
            local_x = float(prev.base_pos[i, 0] - env.world.origin(int(r), int(c))[0])
            height = float(prev.base_pos[i, 2] - env.world.heights(prev.base_pos[i:i + 1, :2])[0])
            pose = float(np.linalg.norm(prev.joint_pos[i] - env.default_pose))  # what `stand_at_target` charges
            speed = float(np.linalg.norm(prev.lin_vel_b[i, :2]))  # still walking, or stopped short?
            rows.append((bool(extras["time_outs"][i]), bool(won), dist, dpsi, steps[i] * env.dt, local_x, height,
                         pose, speed))
t = np.array(rows, dtype=float)
fell, won = t[:, 0] == 0, t[:, 1] == 1
close = (t[:, 0] == 1) & ~won & (t[:, 2] < 0.25)
print(f"{art.name} on {terrain} @ {difficulty}: {n} episodes")
print(f"  success {won.mean():.1%}  fell {fell.mean():.1%} (mean at {t[fell, 4].mean() if fell.any() else 0:.1f} s)  "
      f"timeout close but heading off {close.mean():.1%}  timeout far {(~fell & ~won & ~close).mean():.1%}")
far = ~fell & ~won & ~close
if far.any():
    print(f"  timeout-far distance: median {np.median(t[far, 2]):.2f} m, "
          f"quartiles {np.percentile(t[far, 2], [25, 75]).round(2)}; "
          f"base above the ground {np.median(t[far, 6]):.2f} m (standing ~0.5); "
          f"speed at the end: median {np.median(t[far, 8]):.2f} m/s")
if won.any():
    print(f"  |q - q_d| at the end (rad): successes median {np.median(t[won, 7]):.2f}"
          + (f", far timeouts median {np.median(t[far, 7]):.2f}" if far.any() else ""))
print(f"  heading error at timeouts: median {np.median(t[~fell, 3]) if (~fell).any() else 0:.2f} rad")
edges = np.arange(-TILE_SIZE / 2, TILE_SIZE / 2 + 0.5, 0.5)  # where along the course: x on the tile
for label, which in (("falls", fell), ("far timeouts", far)):
    if which.any():
        counts, _ = np.histogram(t[which, 5], edges)
        print(f"  {label} by tile x: "
              + "  ".join(f"{a:+.1f}..{a + 0.5:+.1f}: {k}" for a, k in zip(edges, counts) if k))
