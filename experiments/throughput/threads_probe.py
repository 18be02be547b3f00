"""1 against 2 threads, in one process and alternating rounds (issue 21, item 3): bare physics of the bench-train
world (`mujoco.batch`, nthread 1 / 2, same start states) and one PPO update of the expert config (torch threads
1 / 2, same stored roll-out). Prints one JSON line: wall seconds per round and the 2-thread speed-up per round.
    python experiments/throughput/threads_probe.py [num_envs] [rounds]
"""

import json
import os
import sys
import time
from types import SimpleNamespace

import mujoco
import torch
from mujoco.batch import Batch
from tensordict import TensorDict

from sim import layout as L
from sim.env import ParkourEnv
from stages.expert.config import ExpertConfig
from stages.ppo import ExpertPPO
from stages.rl_config import expert_ppo_cfg


def _filled_ppo(env, cfg: ExpertConfig) -> ExpertPPO:
    """The expert config's PPO with one roll-out of random actions in its storage."""
    train_cfg = expert_ppo_cfg(cfg.ppo, cfg.actor_obs)
    train_cfg["multi_gpu"] = None
    obs = env.get_observations()
    alg = ExpertPPO.construct_algorithm(obs, SimpleNamespace(num_envs=env.num_envs, num_actions=L.NUM_JOINTS),
                                        train_cfg, "cpu")
    with torch.inference_mode():
        for _ in range(cfg.ppo.num_steps_per_env):
            obs, rewards, dones, extras = env.step(alg.act(obs))
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)
    return alg


def main(num_envs: int = 256, rounds: int = 3) -> dict:
    torch.set_num_threads(1)
    cfg = ExpertConfig(num_envs=num_envs)
    env = ParkourEnv(cfg.env_config())
    alg = _filled_ppo(env, cfg)
    src = env.backend.batch
    state = {k: src.bind(k).copy() for k in ("qpos", "qvel", "ctrl")}
    batches = {n: Batch(env.backend.model, nsim=num_envs, nthread=n) for n in (1, 2)}
    physics, update = {1: [], 2: []}, {1: [], 2: []}
    for _ in range(rounds):
        for n, b in batches.items():
            for k, v in state.items():
                b.bind(k)[:] = v
            b.forward()
            t0 = time.perf_counter()
            for _ in range(cfg.ppo.num_steps_per_env):
                b.step(nstep=env.cfg.decimation, stage=mujoco.mjtStage.mjSTAGE_VEL)
            physics[n].append(time.perf_counter() - t0)
        for n in (1, 2):
            torch.set_num_threads(n)
            t0 = time.perf_counter()
            alg.update()  # the same stored roll-out each time: the cost, not the learning, is measured
            update[n].append(time.perf_counter() - t0)
    torch.set_num_threads(1)
    speedup = lambda d: [round(a / b, 2) for a, b in zip(d[1], d[2])]  # noqa: E731
    return {"num_envs": num_envs, "mixed_precision": alg.use_mixed_precision, "load_1m": round(os.getloadavg()[0], 1),
            "physics_s": {n: [round(x, 3) for x in v] for n, v in physics.items()}, "physics_speedup": speedup(physics),
            "update_s": {n: [round(x, 3) for x in v] for n, v in update.items()}, "update_speedup": speedup(update)}


if __name__ == "__main__":
    print(json.dumps(main(*[int(a) for a in sys.argv[1:]])))
