# The depth student's memory from scratch. The continuation (pipeline.yaml) left the jump at 0-9 % whatever the
# window; here students start from nothing and distil the jump expert alone (the jump-only student of
# experiments/laptop_s14: 0 % after 400 iterations with 8-step windows), so only the window differs: 8-step windows
# in 24-step roll-outs (the control) against 48-step roll-outs, each one window (0.96 s: the gap leaves the cameras'
# view 0.5-1 s before the legs cross it), half the iterations for the same samples. Each stage in a process of its own:
#   PARKOUR_HOME=/tmp/scratch parkour pipeline run experiments/distill_memory/scratch.yaml --stage NAME
# Measured (jump at 0 / 0.1, 64 roll-outs, mean actions): both 0 / 0 %, ending in the gap; the 48-step window's
# imitation loss on jump 0.058 against 0.133. Results in docs/results.md ("The depth student's memory and the jump").
name: distill_memory_scratch
name_prefix: lt_
executor: {kind: local, threads: 1}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  distill:
    terrains: {jump: 1.0}
    num_envs: 128
    iterations: 400
    action_noise_std: 0.2
    deterministic_fraction: 0.5
    checkpoint_every: 25
    distill: {learning_rate: 5.0e-4}
    env:
      num_rows: 10
      difficulty_ranges: {jump: [0.0, 0.2]}

stages:
  jump_start: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  distill_scratch8:
    kind: distill
    inputs: {experts: ["${jump_start}"]}
  distill_scratch48:
    kind: distill
    inputs: {experts: ["${jump_start}"]}
    config: {iterations: 200, distill: {learning_rate: 5.0e-4, num_steps_per_env: 48, gradient_length: 48}}
