"""How well a student's belief decoder (`student.reconstruct`) holds the terrain: its prediction of the elevation
map against the env's, on the map cells that differ from the flat ground (a gap, a box) and on the rest.

usage: python experiments/scripts/belief_probe.py ARTIFACT_DIR TERRAIN DIFFICULTY [ENVS] [STEPS]
"""
import sys

import torch

from stages.evaluate.video import single_policy_env

terrain, difficulty = sys.argv[2], float(sys.argv[3])
n = int(sys.argv[4]) if len(sys.argv) > 4 else 32
steps = int(sys.argv[5]) if len(sys.argv) > 5 else 300
art, env, policy = single_policy_env(sys.argv[1], terrain, difficulty, n)
model = policy.model
if model.decoder is None:
    sys.exit(f"{sys.argv[1]}: the student has no belief decoder (student.reconstruct)")
memory_out = {}
model.memory.register_forward_hook(lambda mod, args, out: memory_out.__setitem__("x", out))
obs = env.reset()
feature_err, flat_err, hits, feature_cells = 0.0, 0.0, 0, 0
with torch.inference_mode():
    for _ in range(steps):
        actions = policy(obs)
        target = obs[model.reconstruct].flatten(1)
        pred = model.decoder(memory_out["x"])
        # a cell off the map's median by > 0.2 m is terrain (the gap's floor, a box top), the rest flat ground
        ground = target.median(dim=1, keepdim=True).values
        feature = (target - ground).abs() > 0.2
        err = (pred - target).abs()
        feature_err += err[feature].sum().item()
        flat_err += err[~feature].sum().item()
        hits += ((pred - ground).abs() > 0.1)[feature].sum().item()
        feature_cells += int(feature.sum())
        obs, _, _, _ = env.step(actions)
total = n * steps * target.shape[1]
print(f"{sys.argv[1]} on {terrain} @ {difficulty}: {n} envs x {steps} steps")
print(f"  terrain cells {feature_cells / total:.1%} of the map: mean |error| {feature_err / max(feature_cells, 1):.3f} m, "
      f"predicted off the ground (> 0.1 m) in {hits / max(feature_cells, 1):.1%}")
print(f"  flat cells: mean |error| {flat_err / max(total - feature_cells, 1):.3f} m")
