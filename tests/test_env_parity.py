"""The torch env against the numpy env it replaced: same seed, same actions, 200 steps on every terrain of the
registry, observations and rewards within 1e-5 and the same episode ends.

The numpy env is `sim/` as of PINNED (the last commit before the env's terms moved to torch), taken from git and run
beside the current one, each in its own interpreter, with everything else (terrains, robot) from this checkout.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
PINNED = "0920502a5ea7c60fe97c736debd7ab4728f92486"  # sim/ with the terms in numpy
STEPS, PER_TERRAIN, TOLERANCE = 200, 2, 1e-5

ROLLOUT = """
import sys
import numpy as np, torch
torch.set_num_threads(1)
from sim.bench import OBS_SETS
from sim.config import EnvConfig
from sim.env import ParkourEnv
from terrains.catalogue import list_terrains

names = [t.name for t in list_terrains()]
env = ParkourEnv(EnvConfig(num_envs=len(names) * int(sys.argv[3]), terrains={n: 1.0 for n in names}, num_rows=3,
                           obs_groups=OBS_SETS["expert"], seed=3, nthread=1))
gen = torch.Generator().manual_seed(3)
obs, rewards, dones = {g: [] for g in env.get_observations().keys()}, [], []
for _ in range(int(sys.argv[2])):
    o, r, d, _ = env.step(0.5 * torch.randn((env.num_envs, env.num_actions), generator=gen))
    for g in obs:
        obs[g].append(o[g].numpy().copy())
    rewards.append(r.numpy().copy())
    dones.append(d.numpy().copy())
np.savez(sys.argv[1], terrain=np.array(env.world.terrain_names)[env.terrain_of_env], reward=np.stack(rewards),
         done=np.stack(dones), **{"obs_" + g: np.stack(v) for g, v in obs.items()})
"""


def _old_sim(dest: Path) -> Path:
    """sim/ at PINNED, unpacked under dest (what the current checkout's other packages import as `sim`)."""
    if shutil.which("git") is None:
        pytest.skip("git is needed to take sim/ at the pinned commit")
    archive = dest / "old.tar"
    done = subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), PINNED, "sim"], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"commit {PINNED} is not in this clone: {done.stderr.decode().strip()}")
    with tarfile.open(archive) as tar:
        tar.extractall(dest / "old", filter="data")
    return dest / "old"


def _rollouts(tmp_path: Path) -> tuple[dict, dict]:
    """(numpy env's, torch env's) recordings, run side by side."""
    runs = {}
    for name, first in (("old", _old_sim(tmp_path)), ("new", ROOT)):
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(first), str(ROOT)])}
        out = tmp_path / f"{name}.npz"
        runs[name] = (out, subprocess.Popen([sys.executable, "-c", ROLLOUT, str(out), str(STEPS), str(PER_TERRAIN)],
                                            env=env, cwd=tmp_path, stderr=subprocess.PIPE))
    for name, (out, proc) in runs.items():
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{name} rollout failed: {err.decode()[-2000:]}"
    return tuple(dict(np.load(runs[k][0])) for k in ("old", "new"))


def test_torch_env_matches_the_numpy_env_on_every_terrain(tmp_path):
    old, new = _rollouts(tmp_path)
    assert old.keys() == new.keys()
    np.testing.assert_array_equal(old["terrain"], new["terrain"])
    np.testing.assert_array_equal(old["done"], new["done"])
    assert old["done"].any()  # resets happen, and the draws after them agree too
    worst = {}
    for t in np.unique(old["terrain"]):
        envs = old["terrain"] == t
        worst[t] = max(float(np.abs(old[k][:, envs] - new[k][:, envs]).max()) for k in old
                       if k.startswith("obs_") or k == "reward")
    print({t: f"{d:.1e}" for t, d in worst.items()})
    assert max(worst.values()) <= TOLERANCE, worst
