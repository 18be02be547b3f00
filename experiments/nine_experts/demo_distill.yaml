# The demo's distillation (pipelines/demo.yaml: the committed walk-only student, 40 DAgger iterations at 64 envs)
# with all nine committed experts as teachers on their nine terrains, against the demo's three (walk, climb, jump),
# each evaluated like the demo (20 roll-outs a cell, a third of the way into each range):
#   PARKOUR_HOME=/tmp/dd parkour pipeline run experiments/nine_experts/demo_distill.yaml
name: demo_distill_nine
name_prefix: dd_
executor: local
include: ../../pipelines/profiles/laptop.yaml

defaults:
  distill:
    num_envs: 64
    iterations: 40
    action_noise_std: 0.2
    deterministic_fraction: 0.5
    env:
      num_rows: 5
      difficulty_ranges: {climb: [0.0, 0.3], climb_down: [0.0, 0.3], jump: [0.0, 0.2], tables: [0.0, 0.5],
                          rock_pile: [0.0, 0.3], low_wall: [0.0, 0.3], beams: [0.0, 0.3],
                          stepping_stones: [0.0, 0.3]}
  evaluate:
    terrains: [walk, climb, climb_down, jump, tables, rock_pile, low_wall, beams, stepping_stones]
    difficulty: 0.3
    terrain_difficulty: {climb: 0.1, climb_down: 0.1, jump: 0.1, tables: 0.15, rock_pile: 0.1, low_wall: 0.1,
                         beams: 0.1, stepping_stones: 0.0}
    episodes: 20
    num_envs: 20
    max_envs: 20

stages:
  walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  climb_down: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down3}}
  jump: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  tables: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  rock_pile: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile2}}
  low_wall: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall2}}
  beams: {kind: import, config: {path: ../../checkpoints/lt_expert_beams2}}
  stones: {kind: import, config: {path: ../../checkpoints/lt_expert_stones3}}
  walk_student: {kind: import, config: {path: ../../checkpoints/lt_distill_walk}}

  distill_three:  # the demo's
    kind: distill
    inputs: {experts: ["${walk}", "${climb}", "${jump}"], start: "${walk_student}"}
    config: {terrains: {walk: 1.0, climb: 1.0, jump: 1.0}}
  distill_nine:
    kind: distill
    inputs:
      experts: ["${walk}", "${climb}", "${climb_down}", "${jump}", "${tables}", "${rock_pile}", "${low_wall}",
                "${beams}", "${stones}"]
      start: "${walk_student}"
    config:
      terrains: {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                 beams: 1.0, stepping_stones: 1.0}
  evaluate:
    kind: evaluate
    inputs: {policies: ["${walk_student}", "${distill_three}", "${distill_nine}"]}
