# The depth student's DAgger iteration at one and at two threads: the demo's distillation (a walk student continued
# on three experts, 64 envs) for 12 iterations, each arm alone on the machine. Read each arm's curves.csv
# (steps_per_s, collect_steps_per_s; the update is the difference). Results: this folder's README.
name: distill_threads
name_prefix: thr_
executor: {kind: local, max_workers: 1}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  distill:
    env: {num_rows: 5, difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2]}}
    terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
    num_envs: 64
    iterations: 12
    action_noise_std: 0.2
    deterministic_fraction: 0.5

stages:
  expert_walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  expert_climb: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  expert_jump: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  start: {kind: import, config: {path: ../../checkpoints/lt_distill_walk}}
  d1:
    kind: distill
    threads: 1
    inputs: &inputs {experts: ["${expert_walk}", "${expert_climb}", "${expert_jump}"], start: "${start}"}
  d2: {kind: distill, threads: 2, inputs: *inputs, config: {seed: 1}}
  d1b: {kind: distill, threads: 1, inputs: *inputs, config: {seed: 2}}
