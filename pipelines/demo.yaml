# `make demo`: the paper's distill -> fine-tune -> evaluate, starting from trained experts instead of training them.
# The experts and the students are committed in checkpoints/, each with its lineage.json; experiments/README.md says
# which experiment made which. The `import` stages register them in this store. The demo's own stages are short (a
# few minutes on 2 cores): the distillation takes a committed walk-only student on to all nine experts (multi-expert
# DAgger, each env labelled by its own terrain's expert), and a short fine-tuning follows. Beside them, the
# committed foundation and fine-tuned students show what the same stages reach in hours.
name: demo
name_prefix: demo_
executor: local
include:  # the committed experts' robot (joint PD, terminations) for every stage; the students' fine-tuning reward
  - profiles/laptop.yaml
  - profiles/finetune_reward.yaml

defaults:
  distill:
    env: {num_rows: 5}  # each terrain on the range its expert trained on (the distill stage reads it from the expert)
  finetune:
    env:
      num_rows: 5
      # climb and jump where their experts trained, the line on the obstacle terrains' range
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3]}
      initial_max_row: 2  # start on the easier rows, not only row 0, where the students never succeed
  evaluate:
    # a third of the way into each expert's trained range: at the top of the ranges every rate reads 0
    terrain_difficulty: {climb: 0.1, jump: 0.1, stepping_stones: 0.0, tables: 0.15, parkour_line: 0.1}

stages:
  expert_walk: {kind: import, config: {path: ../checkpoints/lt_expert_walk_window_fixed}}
  expert_climb: {kind: import, config: {path: ../checkpoints/lt_expert_climb}}
  expert_jump: {kind: import, config: {path: ../checkpoints/lt_expert_jump6}}
  expert_stones: {kind: import, config: {path: ../checkpoints/lt_expert_stones7}}
  # teachers only: `make results` evaluates them (checkpoints/matrix.yaml)
  expert_climb_down: {kind: import, config: {path: ../checkpoints/lt_expert_climb_down11}}
  expert_tables: {kind: import, config: {path: ../checkpoints/lt_expert_tables2}}
  expert_rock_pile: {kind: import, config: {path: ../checkpoints/lt_expert_rock_pile9}}
  expert_low_wall: {kind: import, config: {path: ../checkpoints/lt_expert_low_wall16}}
  expert_beams: {kind: import, config: {path: ../checkpoints/lt_expert_beams3}}
  laptop_walk_student: {kind: import, config: {path: ../checkpoints/lt_distill_walk}}  # distilled from walk alone
  # distilled from walk, climb and jump with half of the envs acting with the student's mean
  laptop_student: {kind: import, config: {path: ../checkpoints/lt_distill6_det}}
  # laptop_student fine-tuned at sigma 0.1 on walk, climb, jump and the parkour line
  laptop_student_finetuned: {kind: import, config: {path: ../checkpoints/lt_finetune_std10}}

  distill:
    kind: distill
    # the walk student goes on learning from the nine experts (from scratch, 40 iterations teach a student next to
    # nothing); the committed students had three teachers (walk, climb, jump)
    inputs:
      experts: ["${expert_walk}", "${expert_climb}", "${expert_climb_down}", "${expert_jump}", "${expert_tables}",
                "${expert_rock_pile}", "${expert_low_wall}", "${expert_beams}", "${expert_stones}"]
      start: "${laptop_walk_student}"
    config:
      terrains: {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                 beams: 1.0, stepping_stones: 1.0}
      num_envs: 64
      iterations: 40
      action_noise_std: 0.2
      deterministic_fraction: 0.5  # half the envs act with the mean: DAgger labels where the noise-free student goes

  finetune:
    kind: finetune
    inputs: {start: "${distill}"}
    config:
      terrains: {walk: 0.3, climb: 0.25, jump: 0.25, parkour_line: 0.2}
      num_envs: 64
      critic_warmup_iterations: 5
      iterations: 15
      learning_rate: 1.0e-4
      init_std: 0.1  # at 0.15 the student learns to rely on its noise: the mean action loses climb
      # KL-adaptive (rsl_rl's schedule): at a fixed 1e-4 a walk student loses more of its walking than with this
      ppo: {schedule: adaptive, desired_kl: 0.01}

  evaluate:
    kind: evaluate
    inputs:
      policies: ["${expert_walk}", "${expert_climb}", "${expert_jump}", "${expert_stones}",
                 "${laptop_walk_student}", "${distill}", "${finetune}", "${laptop_student}",
                 "${laptop_student_finetuned}"]
    config:
      terrains: [walk, climb, jump, stepping_stones, tables, parkour_line]
      difficulty: 0.3
      episodes: 20
      num_envs: 20
      max_envs: 20  # one policy per simulation: a committed policy's cells do not move with the demo's own students
