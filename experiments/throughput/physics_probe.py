"""Intrinsic cost of a physics substep under solver / leg-collision variants of the bench-train world (issue 21).

One thread, plain `mj_step` on copies of the same states (taken from the env after `--warm` policy steps of random
actions of amplitude `--amp`), variants in alternating rounds, the minimum over rounds (what a loaded machine
distorts least). Prints one JSON line: microseconds per substep and the speed-up over today's model.
    python experiments/throughput/physics_probe.py [num_envs] [warm] [amp] [rounds]
"""

import json
import os
import sys
import time

import mujoco
import torch

from sim.env import ParkourEnv
from sim.model import Solver, build_model
from sim.robot import anymal_d
from stages.expert.config import ExpertConfig

VARIANTS = {
    "today": ({}, True),
    "elliptic": ({"cone": "elliptic"}, True),
    "newton4_ls6": ({"iterations": 4, "ls_iterations": 6}, True),
    "no_leg_capsules": ({}, False),
    "no_leg_capsules_newton4": ({"iterations": 4, "ls_iterations": 6}, False),
}


def main(num_envs: int = 64, warm: int = 40, amp: float = 0.3, rounds: int = 5) -> dict:
    torch.set_num_threads(1)
    cfg = ExpertConfig().env_config(num_envs=num_envs)
    env = ParkourEnv(cfg)
    gen = torch.Generator().manual_seed(0)
    for _ in range(warm):
        env.step(amp * torch.randn(num_envs, env.num_actions, generator=gen))
    states = [env.backend.batch.get_data(i) for i in range(num_envs)]
    models = {name: build_model(anymal_d(cfg.pd_stiffness, cfg.pd_damping, leg_capsules=caps), env.world.add_to,
                                Solver(**opts))[0] for name, (opts, caps) in VARIANTS.items()}
    best = dict.fromkeys(models, float("inf"))
    for _ in range(rounds):
        for name, model in models.items():
            work = [mujoco.MjData(model) for _ in states]
            for w, s in zip(work, states):
                w.qpos[:], w.qvel[:], w.ctrl[:], w.time = s.qpos, s.qvel, s.ctrl, s.time
            t0 = time.thread_time()
            for w in work:
                for _ in range(16):
                    mujoco.mj_step(model, w)
            best[name] = min(best[name], (time.thread_time() - t0) / (16 * len(work)))
    return {"num_envs": num_envs, "warm": warm, "amp": amp, "load_1m": round(os.getloadavg()[0], 1),
            **{n: {"us": round(1e6 * v, 1), "speedup": round(best["today"] / v, 2)} for n, v in best.items()}}


if __name__ == "__main__":
    args = [f(a) for f, a in zip((int, int, float, int), sys.argv[1:])]
    print(json.dumps(main(*args)))
