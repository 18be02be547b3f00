"""The PPO update eager against `torch.compile`d (rsl_rl's `torch_compile_mode`), in one process and alternating
rounds on the same stored roll-out: the compiled modules wrap the same parameters, so only the kernels differ.
The committed experts' nets (256-128-64) at one thread. Prints one JSON line: process CPU seconds per update.
    python experiments/throughput/compile_probe.py [num_envs] [rounds] [mode]
"""

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from threads_probe import _filled_ppo  # noqa: E402

from sim.env import ParkourEnv  # noqa: E402
from stages.expert.config import ExpertConfig  # noqa: E402

NETS = {"actor_hidden_dims": [256, 128, 64], "critic_hidden_dims": [256, 128, 64], "num_learning_epochs": 4}


def _update_cpu_s(alg) -> float:
    c0 = time.process_time()
    alg.update()  # the same stored roll-out each time: the cost, not the learning, is measured
    return time.process_time() - c0


def main(num_envs: int = 256, rounds: int = 6, mode: str = "default") -> dict:
    torch.set_num_threads(1)
    cfg = ExpertConfig(num_envs=num_envs, ppo=NETS)
    env = ParkourEnv(cfg.env_config())
    alg = _filled_ppo(env, cfg)
    eager = (alg.actor, alg.critic)
    alg.compile(mode)
    compiled = (alg.actor, alg.critic)
    t0 = time.perf_counter()
    _update_cpu_s(alg)  # compiles
    compile_s = time.perf_counter() - t0
    times: dict[str, list[float]] = {"eager": [], "compiled": []}
    for _ in range(rounds):
        for name, (actor, critic) in (("eager", eager), ("compiled", compiled)):
            alg.actor, alg.critic = actor, critic
            times[name].append(_update_cpu_s(alg))
    med = {k: float(np.median(v)) for k, v in times.items()}
    return {"num_envs": num_envs, "mode": mode, "load_1m": round(os.getloadavg()[0], 1),
            "first_compiled_update_s": round(compile_s, 1),
            "update_cpu_s": {k: [round(x, 3) for x in v] for k, v in times.items()},
            "speedup": round(med["eager"] / med["compiled"], 3)}


if __name__ == "__main__":
    a = sys.argv[1:]
    print(json.dumps(main(*(int(x) for x in a[:2]), *a[2:3])))
