"""Keep copies of a running stage's checkpoint at chosen iterations, as policy artifact directories to evaluate
(`parkour evaluate DIR …`) beside the finished run: a learning curve in success rates, from one run.

usage: python scripts/snapshot.py WORK_DIR CONFIG_FROM OUT_DIR ITER [ITER ...]
WORK_DIR: the stage's work directory ($PARKOUR_HOME/work/<key>), whose checkpoint.pt the runner rewrites every
`checkpoint_every` iterations; CONFIG_FROM: an artifact of the same stage config, whose config.json (the env the
policy trains in: PD gains, terminations) goes with each copy. Polls every 20 s until the last ITER is copied.
"""
import shutil
import sys
import time
from pathlib import Path

import torch

work, config_from, out = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
wanted = sorted(int(a) for a in sys.argv[4:])
while wanted:
    ckpt = work / "checkpoint.pt"
    try:  # the runner replaces the file atomically: what is loaded is one whole checkpoint
        data = torch.load(ckpt, map_location="cpu", weights_only=False)
        it = int(data["iter"])
    except (OSError, RuntimeError, EOFError, KeyError):  # not written yet
        it = -1
    if it >= wanted[0]:
        dest = out / f"it{wanted[0]}"
        tmp = out / f".it{wanted[0]}.partial"
        tmp.mkdir(parents=True, exist_ok=True)
        torch.save(data, tmp / "policy.pt")
        shutil.copy(config_from / "config.json", tmp / "config.json")
        tmp.rename(dest)
        print(f"{dest}: checkpoint of iteration {it}", flush=True)
        wanted.pop(0)
        continue
    time.sleep(20)
