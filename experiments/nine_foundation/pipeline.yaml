# Issue 40 (b): a nine-teacher foundation student, three seeds of one recipe, judged at the working difficulty.
# The earlier nine-teacher runs (experiments/nine_experts/distill_nine.yaml) distilled on each terrain's whole
# training range, where most experts fail (climb 0-0.3, tables 0-0.5, ...), so many labels came from a teacher
# outside its skill. Here each terrain's rows span [0, its working difficulty] (the top of the range where its
# expert reaches >= 80 %, checkpoints/matrix.yaml), so every label comes from a teacher that has the skill there.
# It goes on from the committed three-teacher student (lt_distill6_det: walk, climb, tables) with walk labelled by
# that student's own walk teacher (lt_expert_walk_tuned; experiments/demo_gain: walking survives with it), 10 envs a
# terrain, half of them acting with the student's mean, at 3e-4 (1e-3 collapsed a demo_gain seed in 40 iterations).
# Three seeds at once, one thread each (on 2 cores, beside other work):
#   PARKOUR_HOME=/tmp/nine_foundation parkour pipeline run experiments/nine_foundation/pipeline.yaml
# then the start and the three seeds on the nine terrains at the working difficulty, each alone on 24 envs, as the
# working matrix judges its columns (`make results`), so the cells read against that matrix's experts; the same after
# a second sitting of 400 iterations (`foundation2`, `evaluate2`). The tables: experiments/nine_foundation/table.py.
name: nine_foundation
name_prefix: nf_
executor: {kind: local, threads: 3}
include: ../../pipelines/profiles/laptop.yaml

stages:
  walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  climb_down: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down11}}
  jump: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  tables: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  rock_pile: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile9}}
  low_wall: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall16}}
  beams: {kind: import, config: {path: ../../checkpoints/lt_expert_beams3}}
  stones: {kind: import, config: {path: ../../checkpoints/lt_expert_stones7}}
  student_start: {kind: import, config: {path: ../../checkpoints/lt_distill6_det}}
  walk_matrix: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_window_fixed}}  # the matrix's walk expert

  foundation:
    kind: distill
    seeds: [0, 1, 2]
    threads: 1
    inputs:
      experts: &experts ["${walk}", "${climb}", "${climb_down}", "${jump}", "${tables}", "${rock_pile}",
                         "${low_wall}", "${beams}", "${stones}"]
      start: "${student_start}"
    config: &recipe
      terrains: {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                 beams: 1.0, stepping_stones: 1.0}
      num_envs: 90
      iterations: 400
      action_noise_std: 0.2
      deterministic_fraction: 0.5
      checkpoint_every: 10
      distill: {learning_rate: 3.0e-4}
      env:
        num_rows: 5
        difficulty_ranges: &working {walk: [0.0, 0.15], climb: [0.0, 0.1], climb_down: [0.0, 0.1],
                                     jump: [0.0, 0.1], tables: [0.0, 0.25], rock_pile: [0.0, 0.0],
                                     low_wall: [0.0, 0.05], beams: [0.0, 0.2], stepping_stones: [0.0, 0.0]}

  evaluate:
    kind: evaluate
    threads: 2
    inputs: {policies: ["${student_start}", "${foundation[*]}"]}
    config: &judged
      terrains: [walk, climb, climb_down, jump, tables, rock_pile, low_wall, beams, stepping_stones]
      difficulty: 0.0
      terrain_difficulty: {walk: 0.15, climb: 0.1, climb_down: 0.1, jump: 0.1, tables: 0.25, rock_pile: 0.0,
                           low_wall: 0.05, beams: 0.2, stepping_stones: 0.0}
      episodes: 24
      num_envs: 24
      max_envs: 24

  # the second sitting: each seed 400 iterations more with the same recipe, from where its first sitting ended
  foundation2:
    kind: distill
    threads: 1
    inputs: {experts: *experts, start: "${foundation}"}
    config: *recipe
  evaluate2:
    kind: evaluate
    threads: 2
    inputs: {policies: ["${student_start}", "${foundation2[*]}"]}
    config: *judged

  # each terrain's expert of the matrix on its own terrain, judged as the students are (the reference of the 80 %)
  judge_walk: {kind: evaluate, threads: 2, inputs: {policies: ["${walk_matrix}"]},
               config: {<<: *judged, terrains: [walk]}}
  judge_climb: {kind: evaluate, threads: 2, inputs: {policies: ["${climb}"]}, config: {<<: *judged, terrains: [climb]}}
  judge_climb_down: {kind: evaluate, threads: 2, inputs: {policies: ["${climb_down}"]},
                     config: {<<: *judged, terrains: [climb_down]}}
  judge_jump: {kind: evaluate, threads: 2, inputs: {policies: ["${jump}"]}, config: {<<: *judged, terrains: [jump]}}
  judge_tables: {kind: evaluate, threads: 2, inputs: {policies: ["${tables}"]},
                 config: {<<: *judged, terrains: [tables]}}
  judge_rock_pile: {kind: evaluate, threads: 2, inputs: {policies: ["${rock_pile}"]},
                    config: {<<: *judged, terrains: [rock_pile]}}
  judge_low_wall: {kind: evaluate, threads: 2, inputs: {policies: ["${low_wall}"]},
                   config: {<<: *judged, terrains: [low_wall]}}
  judge_beams: {kind: evaluate, threads: 2, inputs: {policies: ["${beams}"]}, config: {<<: *judged, terrains: [beams]}}
  judge_stepping_stones: {kind: evaluate, threads: 2, inputs: {policies: ["${stones}"]},
                          config: {<<: *judged, terrains: [stepping_stones]}}
