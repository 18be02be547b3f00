"""docs/extending.md's examples work as written: pasted where the page says, they pass the project's own tests."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def doc_example(section: str) -> str:
    """The first Python block under the page's `## {section}` heading."""
    page = (ROOT / "docs" / "extending.md").read_text()
    body = page.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", body, re.S).group(1)


def test_the_reward_term_example_is_one_entry_and_runs_in_the_env(tmp_path):
    code = doc_example("A reward term")
    name = re.search(r"^def (\w+)\(x", code, re.M).group(1)
    # a copy of sim/ with the example among the terms (before the tables that are read from them), first on the path
    shutil.copytree(ROOT / "sim", tmp_path / "sim", ignore=shutil.ignore_patterns("__pycache__"))
    rewards = tmp_path / "sim" / "rewards.py"
    anchor = "\nTERMS: dict"
    source = rewards.read_text()
    assert source.count(anchor) == 1
    rewards.write_text(source.replace(anchor, f"\n\n{code}\n{anchor}"))
    check = f"""
import torch
import sim
from sim import config, rewards
from sim.env import ParkourEnv
from tests.test_one_definition import test_a_reward_parameter_is_one_entry, test_a_reward_term_is_one_entry

assert sim.__file__.startswith({str(tmp_path)!r}), sim.__file__
entry = rewards.REGISTRY[{name!r}]
assert entry.paper_weight == 0.0 and config.RewardConfig().weights[{name!r}] == 0.0  # off unless switched on
test_a_reward_term_is_one_entry()
test_a_reward_parameter_is_one_entry()
assert entry.params, "the example shows a term with a parameter"
for param, spec in entry.params.items():  # each a RewardConfig field, set in YAML under its name
    assert config.RewardConfig.model_fields[param].default == spec.default
logged = []
for scale in (1.0, 2.0):
    params = {{p: s.default * scale for p, s in entry.params.items()}}
    cfg = config.EnvConfig(num_envs=2, num_rows=1, nthread=1, rewards={{"weights": {{{name!r}: -1.0}}, **params}})
    assert all(getattr(cfg.rewards, p) == v for p, v in params.items())
    env = ParkourEnv(cfg)
    _, _, _, extras = env.step(torch.zeros(2, 12))
    assert "/reward/{name}" in extras["log"], sorted(extras["log"])
    logged.append(float(extras["log"]["/reward/{name}"]))
assert logged[0] != logged[1], logged  # the term reads its parameter
"""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    done = subprocess.run([sys.executable, "-c", check], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
