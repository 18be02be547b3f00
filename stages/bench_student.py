"""`parkour bench student`: the foundation student's forward pass for a batch of envs, as in a roll-out step.

Target: <= 10 ms for 256 envs. Depth comes at 15 Hz against the 50 Hz policy, so per step about a third
of the (env, camera) frames are new (`new_fraction`); the student re-encodes only those (stages.models_encoder).
The model is the default `StudentSettings` architecture on the layout of sim/layout.py, with random inputs.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from tensordict import TensorDict

from sim.layout import STUDENT_OBS, group_shape


def bench_student(num_envs: int = 256, steps: int = 50, new_fraction: float = 1 / 3, threads: int = 1,
                  seed: int = 0) -> dict:
    from stages.models import StudentModel
    from stages.rl_config import StudentSettings

    torch.set_num_threads(threads)
    g = torch.Generator().manual_seed(seed)
    obs = TensorDict({k: torch.rand(num_envs, *group_shape(k), generator=g) for k in STUDENT_OBS},
                     batch_size=[num_envs])
    model = StudentModel(obs, {"actor": list(STUDENT_OBS)}, "actor", 12, **StudentSettings().model_dump())
    model.eval()
    cams = group_shape("depth")[0]
    times = []
    with torch.inference_mode():
        for step in range(steps + 3):  # 3 warm-up steps
            new = torch.rand(num_envs, cams, generator=g) < new_fraction
            obs["depth"][new] = torch.rand(int(new.sum()), *group_shape("depth")[1:], generator=g)
            obs["proprio"] = torch.rand(num_envs, *group_shape("proprio"), generator=g)
            t0 = time.perf_counter()
            model(obs)
            if step >= 3:
                times.append(time.perf_counter() - t0)
    ms = np.array(times) * 1e3
    return {"num_envs": num_envs, "steps": steps, "new_fraction": round(new_fraction, 3), "threads": threads,
            "forward_ms_median": round(float(np.median(ms)), 2), "forward_ms_best": round(float(ms.min()), 2),
            "target_ms": 10.0, "met": bool(np.median(ms) <= 10.0)}
