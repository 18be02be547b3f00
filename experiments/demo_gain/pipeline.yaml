# Why the demo's distillation loses walking, and which cheap lever keeps it (issue: the demo must show a gain). The
# demo's own distillation (40 DAgger iterations, 64 envs, the nine experts from the committed walk student) at its
# learning rate (1e-3) against 3e-4, and against a terrain mix that gives walk three shares of eleven instead of one
# of nine; two seeds an arm, then every student and the start on the demo's evaluation terrains (40 roll-outs a cell):
#   PARKOUR_HOME=/tmp/demo_gain parkour pipeline run experiments/demo_gain/pipeline.yaml
name: demo_gain
name_prefix: dg_
executor: {kind: local, threads: 2}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  distill:
    env: {num_rows: 5}

stages:
  expert_walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_window_fixed}}
  expert_climb: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  expert_jump: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  expert_stones: {kind: import, config: {path: ../../checkpoints/lt_expert_stones7}}
  expert_climb_down: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down11}}
  expert_tables: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  expert_rock_pile: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile9}}
  expert_low_wall: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall16}}
  expert_beams: {kind: import, config: {path: ../../checkpoints/lt_expert_beams3}}
  walk_student: {kind: import, config: {path: ../../checkpoints/lt_distill_walk}}

  lr1e3_s0: &arm
    kind: distill
    threads: 1  # two arms side by side on the two cores
    inputs: &inputs
      experts: ["${expert_walk}", "${expert_climb}", "${expert_climb_down}", "${expert_jump}", "${expert_tables}",
                "${expert_rock_pile}", "${expert_low_wall}", "${expert_beams}", "${expert_stones}"]
      start: "${walk_student}"
    config: &demo
      terrains: &nine {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                       beams: 1.0, stepping_stones: 1.0}
      num_envs: 64
      iterations: 40
      action_noise_std: 0.2
      deterministic_fraction: 0.5
      seed: 0
  lr1e3_s1:
    <<: *arm
    config: {<<: *demo, seed: 1}
  lr3e4_s0:
    <<: *arm
    config: {<<: *demo, distill: {learning_rate: 3.0e-4}}
  lr3e4_s1:
    <<: *arm
    config: {<<: *demo, distill: {learning_rate: 3.0e-4}, seed: 1}
  walk3_s0:
    <<: *arm
    config: {<<: *demo, terrains: {<<: *nine, walk: 3.0}}
  walk3_s1:
    <<: *arm
    config: {<<: *demo, terrains: {<<: *nine, walk: 3.0}, seed: 1}

  evaluate:
    kind: evaluate
    inputs:
      policies: ["${walk_student}", "${lr1e3_s0}", "${lr1e3_s1}", "${lr3e4_s0}", "${lr3e4_s1}", "${walk3_s0}",
                 "${walk3_s1}"]
    config:
      terrains: [walk, tables, stepping_stones, climb]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, stepping_stones: 0.0, tables: 0.15}
      episodes: 40
      num_envs: 40
      max_envs: 40
