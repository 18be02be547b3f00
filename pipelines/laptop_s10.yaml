# Session 10 of issue 5: the walk expert on the top of its range. At difficulty 0.9 (0.185 m stairs, 0.37 rad ramp)
# the committed walk expert scores 0 %: 70 % of its episodes end in a fall at the first stair, at ~0.7 m/s, rolling
# sideways (|gravity_b y| 0.8), the rest stand in front of it. Two continuations of it on the upper half of the
# walk range, side by side: the laptop expert reward as it is (a fall costs only the reward that would have
# followed), and the same with the paper's termination penalty back at 1/8 of Table 2's weight. Results in
# docs/results.md ("Session 10").
name: laptop_s10
name_prefix: lt_
executor: local

defaults:
  expert:  # laptop.yaml's expert block
    num_envs: 256
    iterations: 800
    init_from_std: 0.2
    checkpoint_every: 25
    eval_episodes: 0
    terrains: {walk: 1.0}
    env:
      num_rows: 10
      pd_stiffness: 150.0
      pd_damping: 4.0
      joint_velocity_termination: false
      termination_tilt_deg: 70.0
      difficulty_ranges: {walk: [0.5, 1.0]}
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
    ppo:
      init_std: 0.5
      desired_kl: 0.04
      entropy_coef: 0.001
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]
  evaluate:
    env: {pd_stiffness: 150.0, pd_damping: 4.0, joint_velocity_termination: false, termination_tilt_deg: 70.0}

stages:
  walk_start: {kind: import, config: {path: ../checkpoints/lt_expert_walk_tuned}}
  expert_walk_upper:
    kind: expert
    inputs: {init_from: "${walk_start}"}
  # stopped at iteration 620: curriculum rows 0.96 -> 1.0-1.2 from iteration 300 on, training success 0.46 -> 0.35
  # (a snapshot at 400: 51.6 / 34.4 / 3.1 % at 0.6 / 0.75 / 0.9, 64 roll-outs)
  # -250 x dt = -5 a fall, about the value of the episode still to come (mean step reward ~0.04, gamma 0.99)
  expert_walk_upper_term:
    kind: expert
    inputs: {init_from: "${walk_start}"}
    config:
      env:
        rewards: {weights: {velocity_to_target: 3.0, termination: -250.0}}
  # stopped at iteration 400 (a snapshot there: 21.9 / 3.1 / 0 % at 0.6 / 0.75 / 0.9 against expert_walk_upper's
  # 51.6 / 34.4 / 3.1 %): the penalty slowed the curriculum (rows 0.61 against 0.96 by iteration 300)
  # The adaptive step held the learning rate at 2e-5 - 8e-5: at std 0.2 KL 0.04 is a small change of the mean.
  # The same continuation with 4x the KL target
  expert_walk_upper_kl:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config: {ppo: {desired_kl: 0.16}}
  # Its falls (0.75, iteration 400) come at the start of the course at 0.8 m/s, the exploration term's target speed,
  # with knee / shank contact in 23 % of the last second's steps: the same continuation with the exploration term
  # asking for 0.6 m/s (the course still fits t*: 5.5 m in 9.2 s of 10)
  expert_walk_upper_slow:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config: {env: {rewards: {target_speed: 0.6}}}
  evaluate_upper:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${expert_walk_upper}", "${expert_walk_upper_term}"]}
    config: {terrains: [walk], difficulty: 0.9, episodes: 1000, num_envs: 250}
