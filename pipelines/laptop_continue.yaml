# Session 4 of issue 5: continue the committed laptop experts (checkpoints/, made by laptop_walk.yaml and
# laptop.yaml) with what session 3 found, add a low-wall expert (started from climb, as the paper does), and run
# distill -> fine-tune -> evaluate on the result. Same robot, terminations and reward shaping as laptop.yaml.
# Changes against laptop.yaml, each measured in docs/results.md:
#   - std after init_from 0.15 and entropy_coef 0: the experts' std had grown back to 0.23-0.29 (jump: sampled
#     actions 47 % training success, the mean 7.5 %), i.e. they relied on their noise again
#   - distillation: 4 epochs of 3 truncated-BPTT windows (8 steps) per iteration, 12 optimizer steps instead of 1
name: laptop_continue
name_prefix: lt_
executor: local

defaults:
  expert:
    num_envs: 256
    iterations: 300
    init_from_std: 0.15
    checkpoint_every: 25
    eval_episodes: 0
    env:
      num_rows: 10
      pd_stiffness: 150.0
      pd_damping: 4.0
      joint_velocity_termination: false
      termination_tilt_deg: 70.0
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
    ppo:
      init_std: 0.5
      desired_kl: 0.04
      entropy_coef: 0.0
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]
  distill:
    env: &env
      pd_stiffness: 150.0
      pd_damping: 4.0
      joint_velocity_termination: false
      termination_tilt_deg: 70.0
      num_rows: 10
      difficulty_ranges: &laptop_ranges
        climb: [0.0, 0.3]
        jump: [0.0, 0.3]
        low_wall: [0.0, 0.3]
        parkour_line: [0.0, 0.3]
        climb_down_stones: [0.0, 0.3]
  finetune:
    env:
      <<: *env
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        weights: {termination: 0.0}
  evaluate:
    env: {pd_stiffness: 150.0, pd_damping: 4.0, joint_velocity_termination: false, termination_tilt_deg: 70.0}

stages:
  walk_start: {kind: import, config: {path: ../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../checkpoints/lt_expert_climb}}
  jump_start: {kind: import, config: {path: ../checkpoints/lt_expert_jump}}

  expert_climb2:
    kind: expert
    config: {terrains: {climb: 1.0}, env: {difficulty_ranges: {climb: [0.0, 0.3]}}}
    inputs: {init_from: "${climb_start}"}
  expert_low_wall:  # 0.20-0.35 m walls, 0.10-0.16 m thick
    kind: expert
    config: {terrains: {low_wall: 1.0}, env: {difficulty_ranges: {low_wall: [0.0, 0.3]}}}
    inputs: {init_from: "${climb_start}"}
  expert_jump2:
    kind: expert
    config: {terrains: {jump: 1.0}, env: {difficulty_ranges: {jump: [0.0, 0.3]}}}
    inputs: {init_from: "${jump_start}"}
  expert_walk2:
    kind: expert
    config: {terrains: {walk: 1.0}, init_from_std: 0.12}
    inputs: {init_from: "${walk_start}"}
