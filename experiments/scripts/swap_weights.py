"""Which part of a policy's weights carries a change of behaviour: success on one terrain of policy A with the
tensors whose names start with each PREFIX taken from policy B (same architecture), one line per prefix set.

usage: python experiments/scripts/swap_weights.py A_DIR B_DIR TERRAIN DIFFICULTY ENVS PREFIXES [PREFIXES ...]
       PREFIXES: comma-separated name prefixes ("memory,encoder"); "-" takes nothing (A itself), "*" everything (B)
"""
import sys

from sim.env import ParkourEnv
from stages.evaluate.config import EvaluateConfig
from stages.policy import read_policy, trained_env
from stages.rollout import success_rate

a_dir, b_dir, terrain, difficulty, n = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), int(sys.argv[5])
a, b = read_policy(a_dir), read_policy(b_dir)
if a.state_dict.keys() != b.state_dict.keys():
    sys.exit(f"{a_dir} and {b_dir}: the policies' tensors differ by name; not one architecture")
cfg = EvaluateConfig(terrains=[terrain], difficulty=difficulty, episodes=n, num_envs=n,
                     env={**trained_env([a_dir]), "nthread": 1})


def success(state: dict) -> float:
    env = ParkourEnv(cfg.env_config(terrain, a.env_obs_groups()))
    a.state_dict = state
    return success_rate(a.build(env.get_observations()), env, n)[0]


start = dict(a.state_dict)
for spec in sys.argv[6:]:
    prefixes = () if spec == "-" else ("",) if spec == "*" else tuple(spec.split(","))
    state = {k: (b.state_dict[k] if k.startswith(prefixes) else v) for k, v in start.items()}
    print(f"{terrain} @ {difficulty}, {n} roll-outs, from B: {spec:30s} success {success(state):.1%}", flush=True)
