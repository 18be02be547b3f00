"""How often random actions topple the robot, per joint PD setting: terminations per env-step on `walk`.

usage: python experiments/scripts/fall_rate.py [ACTION_STD] [STEPS]     (experiments/results-history.md, walk expert, point 4)
"""
import sys

import torch

from sim.config import EnvConfig
from sim.env import ParkourEnv

std = float(sys.argv[1]) if len(sys.argv) > 1 else 0.3
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 250
for kp, kd in ((80.0, 2.0), (150.0, 4.0), (250.0, 6.0)):
    env = ParkourEnv(EnvConfig(num_envs=64, terrains={"walk": 1.0}, num_rows=10, joint_velocity_termination=False,
                               pd_stiffness=kp, pd_damping=kd, nthread=1))
    g = torch.Generator().manual_seed(0)
    ends = 0
    for _ in range(steps):
        _, _, dones, _ = env.step(torch.randn(64, 12, generator=g) * std)
        ends += int(dones.sum())
    print(f"PD {kp:g}/{kd:g}: {ends / (64 * steps):.4%} of env-steps end in a fall (tilt > 135 deg)")
