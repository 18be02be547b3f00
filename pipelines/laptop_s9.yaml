# Session 9 of issue 5: where in the student the fine-tuning collapse lives. Every session-8 fine-tuning of
# lt_distill6_det on the mix collapsed. Swapping the collapsed policy's weights into the start one part at a time
# (scripts/swap_weights.py, 64 roll-outs): the depth encoder's share of the update alone raised walk 50 -> 66 %,
# climb 45 -> 73 %, the parkour line 41 -> 48 %; the memory's share alone (walk 6 %) or the head's (3 %) broke it.
# So: fine-tune with the memory and the head frozen (`frozen`), the encoder learning. The two arms repeat session 8's
# collapsed controls `finetune_shared` (the session-7 reward) and `finetune_task_only` (task terms only) with that
# one change. Results in docs/results.md ("Session 9").
name: laptop_s9
name_prefix: lt_
executor: local

defaults:
  distill:  # session 7's continuation of lt_distill6 (distill6_det): 128 envs, sigma 0.2, half the envs noise-free
    num_envs: 128
    action_noise_std: 0.2
    deterministic_fraction: 0.5
    checkpoint_every: 25
    iterations: 150
    terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
    env:
      pd_stiffness: 150.0
      pd_damping: 4.0
      joint_velocity_termination: false
      termination_tilt_deg: 70.0
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3]}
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
  walk_start: {kind: import, config: {path: ../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../checkpoints/lt_expert_climb}}
  jump6_start: {kind: import, config: {path: ../checkpoints/lt_expert_jump6}}
  distill6_det_start: {kind: import, config: {path: ../checkpoints/lt_distill6_det}}

  finetune_encoder:  # laptop_s8's finetune_shared, the memory and the head frozen
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {frozen: [memory, mlp]}
  finetune_encoder_task:  # laptop_s8's finetune_task_only, the memory and the head frozen
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config:
      frozen: [memory, mlp]
      env: &task_only
        pd_stiffness: 150.0
        pd_damping: 4.0
        joint_velocity_termination: false
        termination_tilt_deg: 70.0
        num_rows: 10
        difficulty_ranges:
          {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3], climb_down_stones: [0.0, 0.3]}
        initial_max_row: 4
        rewards:
          only_positive: true
          unclipped: [termination, dont_wait, stand_at_target]
          exploration_fade_success: null
          penalty_start_scale: 0.0
          weights: {velocity_to_target: 3.0, termination: 0.0}
  evaluate_encoder:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_encoder}", "${finetune_encoder_task}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables]}
