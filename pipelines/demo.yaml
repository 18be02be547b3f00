# `make demo`: the paper's distill -> fine-tune -> evaluate, starting from trained experts instead of training them.
# The experts (and three laptop students, for comparison) are committed in checkpoints/: made by pipelines/laptop.yaml,
# laptop_continue.yaml, laptop_experts.yaml, laptop_s6.yaml and laptop_s7.yaml, packed with `parkour registry pack`,
# each with its lineage.json (checkpoints/README.md says how to reproduce them). The `import` stages register them in
# this store; the distillation and fine-tuning here are short (a few minutes on 2 cores), so the demo's own student
# is far weaker than the laptop ones.
name: demo
name_prefix: demo_
executor: local

defaults:
  distill:
    env: &env
      pd_stiffness: 150.0  # the experts' joint PD (laptop.yaml): a stage refuses a policy trained on other gains
      pd_damping: 4.0
      joint_velocity_termination: false
      termination_tilt_deg: 70.0
      num_rows: 5
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], tables: [0.0, 0.5], parkour_line: [0.0, 0.3]}
  finetune:
    env:
      <<: *env
      initial_max_row: 2  # start on the easier rows, not only row 0, where the students fail (laptop_continue.yaml)
      rewards:  # the experts' own reward (laptop_experts.yaml): under laptop.yaml's fine-tuning reward (no velocity
        # shaping, full penalties) a walk student fell from 70 to 20 %, under this one to 38 % (laptop_s6.yaml)
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
  evaluate:
    env: {pd_stiffness: 150.0, pd_damping: 4.0, joint_velocity_termination: false, termination_tilt_deg: 70.0}
    # a third of the way into each laptop range (laptop.yaml's evaluate_easy): at the top every rate reads 0
    terrain_difficulty: {climb: 0.1, jump: 0.1, stepping_stones: 0.0, tables: 0.15, parkour_line: 0.1}

stages:
  expert_walk: {kind: import, config: {path: ../checkpoints/lt_expert_walk_tuned}}
  expert_climb: {kind: import, config: {path: ../checkpoints/lt_expert_climb}}
  expert_jump: {kind: import, config: {path: ../checkpoints/lt_expert_jump6}}  # session 5 (laptop_experts.yaml)
  expert_stones: {kind: import, config: {path: ../checkpoints/lt_expert_stones3}}  # session 5, evaluated only
  expert_tables: {kind: import, config: {path: ../checkpoints/lt_expert_tables}}
  laptop_finetune: {kind: import, config: {path: ../checkpoints/lt_finetune}}
  laptop_walk_student: {kind: import, config: {path: ../checkpoints/lt_distill_walk}}  # session 6, walk expert only
  # session 7: lt_distill6 (session 6, walk + climb + jump6) distilled 150 iterations more, half of the envs acting
  # with the student's mean (laptop_s7.yaml): climbs with its mean action (50 % on climb @ 0.1, lt_distill6: 2-5 %)
  laptop_student: {kind: import, config: {path: ../checkpoints/lt_distill6_det}}
  # session 9: laptop_student fine-tuned 15 + 120 iterations at sigma 0.1 on walk, climb, jump and the parkour line
  # (laptop_s9.yaml): walk 52 -> 78 %, parkour line 34 -> 44 %, tables 94 -> 97 %, climb 47 -> 5 %
  laptop_student_finetuned: {kind: import, config: {path: ../checkpoints/lt_finetune_std10}}

  distill:
    kind: distill
    inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_jump}"]}  # as laptop.yaml: not tables
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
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
      init_std: 0.1  # at 0.15 the student learns to rely on its noise: the mean action lost climb (laptop_s9.yaml)
      # KL-adaptive (rsl_rl's schedule): a walk student at 66 % fell to 38 % in 80 iterations at a fixed 1e-4 and to
      # 52 % with this, which sat at its 1e-5 floor throughout (laptop_s6.yaml: finetune_walk2, finetune_walk3)
      ppo: {schedule: adaptive, desired_kl: 0.01}

  evaluate:
    kind: evaluate
    inputs:
      policies: ["${expert_walk}", "${expert_climb}", "${expert_jump}", "${expert_stones}", "${expert_tables}",
                 "${distill}", "${finetune}", "${laptop_finetune}", "${laptop_walk_student}",
                 "${laptop_student}", "${laptop_student_finetuned}"]
    config:
      terrains: [walk, climb, jump, stepping_stones, tables, parkour_line]
      difficulty: 0.3
      episodes: 20
      num_envs: 20
      max_envs: 20  # one policy per simulation: a committed policy's cells do not move with the demo's own students
