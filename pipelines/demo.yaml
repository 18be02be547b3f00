# `make demo`: the paper's distill -> fine-tune -> evaluate, starting from trained experts instead of training them.
# The experts and the students are committed in checkpoints/, each with its lineage.json naming the pipeline and
# stage that made it and every ancestor. The `import` stages register them in this store. The demo's own stages are short (a
# few minutes on 2 cores): the distillation teaches a committed walk-only student the tables skill (multi-expert DAgger,
# each env labelled by its own terrain's expert: walk by the expert the student was distilled from, tables by the
# tables expert), and a short fine-tuning on walk, tables and the parkour line follows. With nine teachers instead,
# 40 iterations lost the student's walking (each terrain got a ninth of the envs); these two teachers, walk labelled
# by the student's own teacher, kept it.
# Beside them, the committed foundation and fine-tuned students show what the same stages reach in hours.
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
      # tables where its expert trained, the line on the obstacle terrains' range
      difficulty_ranges: {tables: [0.0, 0.5], parkour_line: [0.0, 0.3]}
      initial_max_row: 2  # start on the easier rows, not only row 0, where the students never succeed
  evaluate:
    # a third of the way into each expert's trained range: at the top of the ranges every rate reads 0
    terrain_difficulty: {climb: 0.1, jump: 0.1, stepping_stones: 0.0, tables: 0.15, parkour_line: 0.1}

stages:
  expert_walk: {kind: import, config: {path: ../checkpoints/lt_expert_walk_window_fixed}}
  # the expert the walk student was distilled from: its teacher for walk here too
  expert_walk_tuned: {kind: import, config: {path: ../checkpoints/lt_expert_walk_tuned}}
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
    # one thread: torch splits its reductions by thread, so only a fixed count makes a rerun draw the same floats
    threads: 1
    # the walk student goes on learning from two experts: walk by its own teacher, tables by the tables expert
    inputs:
      experts: ["${expert_walk_tuned}", "${expert_tables}"]
      start: "${laptop_walk_student}"
    config:
      terrains: {walk: 1.0, tables: 1.0}
      num_envs: 64
      iterations: 40
      action_noise_std: 0.2
      deterministic_fraction: 0.5  # half the envs act with the mean: DAgger labels where the noise-free student goes

  finetune:
    kind: finetune
    threads: 1  # as the distillation: a fresh store draws the same floats
    inputs: {start: "${distill}"}
    config:
      terrains: {walk: 0.35, tables: 0.35, parkour_line: 0.3}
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
      policies: ["${expert_walk_tuned}", "${expert_tables}", "${expert_climb}", "${expert_stones}",
                 "${laptop_walk_student}", "${distill}", "${finetune}", "${laptop_student}",
                 "${laptop_student_finetuned}"]
    config:
      terrains: [walk, tables, stepping_stones, climb, parkour_line]
      difficulty: 0.3
      episodes: 20
      num_envs: 20
      max_envs: 20  # one policy per simulation: a committed policy's cells do not move with the demo's own students
