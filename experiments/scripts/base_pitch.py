"""The base's pitch while policies walk a terrain (deterministic, the evaluation's env): a nose-up gait points the
depth cameras away from the ground in front of the feet.

usage: python experiments/scripts/base_pitch.py TERRAIN DIFFICULTY ARTIFACT_DIR [ARTIFACT_DIR ...]
"""
import sys

import numpy as np
import torch

from stages.evaluate.video import single_policy_env

terrain, difficulty = sys.argv[1], float(sys.argv[2])
for ref in sys.argv[3:]:
    art, env, policy = single_policy_env(ref, terrain, difficulty, 16)
    obs, pitches = env.reset(), []
    with torch.inference_mode():
        for t in range(200):
            obs, _, _, _ = env.step(policy(obs))
            w, x, y, z = env._state.base_quat.T
            if t >= 25:  # past the reset transient
                pitches.append(np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))))  # + = nose down
    p = np.concatenate(pitches)
    q1, q3 = np.percentile(p, [25, 75])
    print(f"{ref} on {terrain} @ {difficulty}: base pitch (deg, + nose down) median {np.median(p):.1f}, "
          f"quartiles {q1:.1f} / {q3:.1f}")
