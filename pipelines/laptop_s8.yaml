# Session 8 of issue 5: why fine-tuning lowers the student's own reward. In every fine-tuning since session 6 the
# KL-adaptive schedule took the learning rate to rsl_rl's 1e-5 floor in the first PPO iteration (the CNN + LSTM
# student at sigma 0.15 moves more than twice the KL target at any larger step), and rsl_rl steps actor and critic
# with one optimizer: the fresh critic learnt at 1e-3 during its warm-up, then at 1e-5 (its value loss rose 0.05-0.09
# -> 0.3-0.45 when PPO began, session 7's mix). Both arms fine-tune lt_distill6_det on its three experts' terrains
# plus the parkour line; in one the critic keeps its own Adam at 1e-3 (`critic_learning_rate`).
# Results in docs/results.md ("Session 8").
name: laptop_s8
name_prefix: lt_
executor: local

defaults:
  finetune:  # session 7's recipe: the experts' reward, KL-adaptive steps from 1e-4, sigma 0.15
    num_envs: 128
    critic_warmup_iterations: 15
    iterations: 120
    learning_rate: 1.0e-4
    init_std: 0.15
    ppo: {schedule: adaptive, desired_kl: 0.01}
    terrains: {walk: 0.3, climb: 0.25, jump: 0.25, parkour_line: 0.2}
    env:
      pd_stiffness: 150.0
      pd_damping: 4.0
      joint_velocity_termination: false
      termination_tilt_deg: 70.0
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3], climb_down_stones: [0.0, 0.3]}
      initial_max_row: 4
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
  evaluate:
    env: {pd_stiffness: 150.0, pd_damping: 4.0, joint_velocity_termination: false, termination_tilt_deg: 70.0}
    difficulty: 0.3
    terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15}
    episodes: 64
    num_envs: 64
    max_envs: 64

stages:
  distill6_det_start: {kind: import, config: {path: ../checkpoints/lt_distill6_det}}

  finetune_shared:  # the control: one optimizer, the critic's steps follow the actor's schedule
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
  finetune_critic:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {critic_learning_rate: 1.0e-3}
  evaluate_critic:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_shared}", "${finetune_critic}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables]}
