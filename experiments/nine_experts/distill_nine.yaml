# The laptop foundation student taught by all nine experts. From scratch a depth student takes ~1000 DAgger
# iterations (over an hour alone on a core for three teachers), so this goes on from the committed student
# (lt_distill6_det: walk, climb, jump; it walks and climbs, it does not jump) with the nine committed experts on
# their nine terrains, each on its trained range, in 48-step roll-outs that are one BPTT window each (the window
# that kept walk and climb where the 8-step control lost them, experiments/distill_memory). Then the student before
# and after on the nine terrains, a third of the way into each range (64 roll-outs a cell):
#   PARKOUR_HOME=/tmp/nine9 parkour pipeline run experiments/nine_experts/distill_nine.yaml
# Measured (2026-12-21): the start against the nine-teacher student, % — walk 39 / 31, climb 41 / 5, climb down
# 14 / 0, jump 2 / 0, tables 98 / 2, rock pile 27 / 50, beams 11 / 0, low wall and stepping stones 0 / 0. Not committed.
name: distill_nine
name_prefix: lt_
executor: {kind: local, threads: 2}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  distill:
    num_envs: 252  # 28 a terrain
    iterations: 100
    action_noise_std: 0.2
    deterministic_fraction: 0.5
    checkpoint_every: 10
    distill: {learning_rate: 5.0e-4, num_steps_per_env: 48, gradient_length: 48}
    env:
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], climb_down: [0.0, 0.3], jump: [0.0, 0.2], tables: [0.0, 0.5],
                          rock_pile: [0.0, 0.3], low_wall: [0.0, 0.3], beams: [0.0, 0.3],
                          stepping_stones: [0.0, 0.3]}
  evaluate:
    terrains: [walk, climb, climb_down, jump, tables, rock_pile, low_wall, beams, stepping_stones]
    difficulty: 0.3
    terrain_difficulty: {climb: 0.1, climb_down: 0.1, jump: 0.1, tables: 0.15, rock_pile: 0.1, low_wall: 0.1,
                         beams: 0.1, stepping_stones: 0.1}
    episodes: 64
    num_envs: 64

stages:
  walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  climb_down: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down6}}
  climb_down11: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down11}}  # the scratch student's
  jump: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  tables: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  rock_pile: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile5}}
  low_wall: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall2}}
  beams: {kind: import, config: {path: ../../checkpoints/lt_expert_beams3}}
  stones: {kind: import, config: {path: ../../checkpoints/lt_expert_stones3}}
  student_start: {kind: import, config: {path: ../../checkpoints/lt_distill6_det}}

  distill_nine:
    kind: distill
    inputs:
      experts: ["${walk}", "${climb}", "${climb_down}", "${jump}", "${tables}", "${rock_pile}", "${low_wall}",
                "${beams}", "${stones}"]
      start: "${student_start}"
    config:
      terrains: {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                 beams: 1.0, stepping_stones: 1.0}
  evaluate:
    kind: evaluate
    inputs: {policies: ["${student_start}", "${distill_nine}"]}

  # From scratch as lt_distill6 was made (24-step roll-outs in 8-step windows, ~128 envs) for 400 of its 1000
  # iterations (~1 h at one thread here), with half the envs acting with the mean (lt_distill6_det's change) and
  # all nine teachers instead of three:
  #   PARKOUR_HOME=/tmp/nine9 parkour pipeline run experiments/nine_experts/distill_nine.yaml \
  #     --stage distill_nine_scratch
  # Measured against lt_distill6 / lt_distill6_det (64 roll-outs a cell): climb down 67 % (34 / 11), tables 73 (25 /
  # 94), walk 16 (44 / 38), climb 0 (5 / 41), rock pile 17 (41 / 41), low wall 8 (0 / 0). Not committed.
  distill_nine_scratch:
    kind: distill
    threads: 1  # its roll-out is serial: a second thread gave ~nothing
    inputs: &scratch_inputs
      experts: ["${walk}", "${climb}", "${climb_down11}", "${jump}", "${tables}", "${rock_pile}", "${low_wall}",
                "${beams}", "${stones}"]
    config: &scratch_config
      terrains: {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                 beams: 1.0, stepping_stones: 1.0}
      num_envs: 126  # 14 a terrain
      iterations: 400
      checkpoint_every: 25
      distill: {learning_rate: 5.0e-4}

  # The same for 500 iterations (~2 h at one thread beside expert trainings):
  #   PARKOUR_HOME=/tmp/nine9 parkour pipeline run experiments/nine_experts/distill_nine.yaml --stage distill_nine_long
  # Measured (docs/results.md, 64 roll-outs a cell): below the 400-iteration run on climb down 23 %, tables 25,
  # walk 5, rock pile 2; beams 12, climb 0. Not committed.
  distill_nine_long:
    kind: distill
    threads: 1
    inputs: *scratch_inputs
    config: {<<: *scratch_config, iterations: 500}
