"""The depth noise model on one step's camera images (256 envs x 4 cameras at 15 of 50 Hz: ~300 rendered frames of the
benchmark world), with the C edge kernel and with numpy (PARKOUR_NOISE_KERNEL=0), in alternating rounds. JSON out.

usage: python experiments/scripts/bench_noise.py [ROUNDS]
"""
import json
import os
import sys
import time

import numpy as np
import torch

from sim.bench import ALL_TERRAINS, _bench_config
from sim.env import ParkourEnv
from sim.sensors import noise as N

torch.set_num_threads(1)
rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 4
env = ParkourEnv(_bench_config("student", 256, 5, ALL_TERRAINS, 0))
state = env.backend.state()
images = env.depth.cameras.render(state.base_pos, state.base_quat).reshape(-1, 32, 48)[:300].astype(np.float32)
slots = np.arange(len(images))
os.environ["PARKOUR_NOISE_KERNEL"] = "1"
built = N.edge_kernel() is not None  # without a compiler both rounds run numpy
ms: dict[str, list[float]] = {"kernel": [], "numpy": []}
for _ in range(rounds):
    for path, flag in (("kernel", "1"), ("numpy", "0")):
        os.environ["PARKOUR_NOISE_KERNEL"] = flag
        N.edge_kernel.cache_clear()
        model = N.DepthNoiseModel(N.DepthNoiseConfig(), 256, 4, np.random.default_rng(0))
        model.apply(images, env_ids=slots // 4, cam_ids=slots % 4)
        t0 = time.perf_counter()
        for _ in range(50):
            model.apply(images, env_ids=slots // 4, cam_ids=slots % 4)
        ms[path].append((time.perf_counter() - t0) / 50 * 1e3)
print(json.dumps({"images": len(images), "rounds": rounds, "kernel_built": built,
                  **{f"{k}_ms_median": round(sorted(v)[len(v) // 2], 2) for k, v in ms.items()}}))
