# The demo's distillation with two teachers instead of nine: walk by the walk student's own teacher
# (lt_expert_walk_tuned, which lt_distill_walk was distilled from) and tables, half the envs each; two seeds, then
# the start and both on the demo's evaluation terrains (40 roll-outs a cell):
#   PARKOUR_HOME=/tmp/demo_gain2 parkour pipeline run experiments/demo_gain/own_teacher.yaml
name: demo_gain_own
name_prefix: dgo_
executor: {kind: local, threads: 2}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  distill:
    env: {num_rows: 5}

stages:
  expert_walk_tuned: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  expert_tables: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  walk_student: {kind: import, config: {path: ../../checkpoints/lt_distill_walk}}

  own_tables_s0: &arm
    kind: distill
    threads: 1
    inputs:
      experts: ["${expert_walk_tuned}", "${expert_tables}"]
      start: "${walk_student}"
    config: &cfg
      terrains: {walk: 1.0, tables: 1.0}
      num_envs: 64
      iterations: 40
      action_noise_std: 0.2
      deterministic_fraction: 0.5
      seed: 0
  own_tables_s1:
    <<: *arm
    config: {<<: *cfg, seed: 1}

  evaluate:
    kind: evaluate
    inputs: {policies: ["${walk_student}", "${own_tables_s0}", "${own_tables_s1}"]}
    config:
      terrains: [walk, tables, stepping_stones, climb]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, stepping_stones: 0.0, tables: 0.15}
      episodes: 40
      num_envs: 40
      max_envs: 40
