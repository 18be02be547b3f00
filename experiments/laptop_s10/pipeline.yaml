# Session 10 of issue 5: the walk expert on the top of its range. At difficulty 0.9 (0.185 m stairs, 0.37 rad ramp)
# the committed walk expert scores 0 %: 70 % of its episodes end in a fall at the first stair, at ~0.7 m/s, rolling
# sideways (|gravity_b y| 0.8), the rest stand in front of it. Two continuations of it on the upper half of the
# walk range, side by side: the laptop expert reward as it is (a fall costs only the reward that would have
# followed), and the same with the paper's termination penalty back at 1/8 of Table 2's weight. Results in
# experiments/results-history.md ("Session 10").
name: laptop_s10
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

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

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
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
        rewards: {weights: {termination: -250.0}}
  # stopped at iteration 400 (a snapshot there: 21.9 / 3.1 / 0 % at 0.6 / 0.75 / 0.9 against expert_walk_upper's
  # 51.6 / 34.4 / 3.1 %): the penalty slowed the curriculum (rows 0.61 against 0.96 by iteration 300)
  # The adaptive step held the learning rate at 2e-5 - 8e-5: at std 0.2 KL 0.04 is a small change of the mean.
  # The same continuation with 4x the KL target
  expert_walk_upper_kl:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config: {ppo: {desired_kl: 0.16}}
  # stopped at iteration 285: the larger steps (learning rate 7e-5 -> 1.1e-3) grew the std 0.20 -> 0.42 and training
  # success fell 0.20 -> 0.003 from iteration 200
  #
  # Its falls (0.75, iteration 400) come at the start of the course at 0.8 m/s, the exploration term's target speed,
  # with knee / shank contact in 23 % of the last second's steps: the same continuation with the exploration term
  # asking for 0.6 m/s (the course still fits t*: 5.5 m in 9.2 s of 10)
  expert_walk_upper_slow:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config: {env: {rewards: {target_speed: 0.6}}}
  # stopped at iteration 408: rows 0.60 (expert_walk_upper: 1.17 at 400), std 0.20 -> 0.29
  #
  # expert_walk_upper's mean reward terms per step over its last 100 iterations: velocity_to_target +0.015, the two
  # tracking terms +0.03, torque_limit -0.21, joint_velocity_limit -0.088 (the committed walk expert's: -0.001 and
  # -0.005 at the start of its training, -0.073 and -0.077 at its end, as penalty_start_scale's ramp brought them in,
  # while its training success fell 0.79 -> 0.47). With only_positive, a step they push below 0 says nothing about
  # progress. At std 0.2 the action noise alone jitters the joint targets by ~0.1 rad a step: 15 N m of PD demand
  # at 150 N m/rad and ~5 rad/s. The same continuation with both limit penalties at 1/10 of Table 2's weight
  expert_walk_upper_limits:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config:
      env:
        rewards: &light_limits {weights: {torque_limit: -0.02, joint_velocity_limit: -0.1}}
  # Faster up the curriculum than expert_walk_upper (rows 0.85 against 0.50 at iteration 150), then the same
  # plateau (rows 1.1-1.2 from iteration 200, training success 0.47 -> 0.35); stopped at iteration 414.
  # With the curriculum the robots stay on rows 0-2 of the upper range and rarely meet 0.9. The same continuation
  # with the rows drawn uniformly and kept (curriculum off): robots spread evenly over difficulty 0.5-1.0 (stairs of
  # 0.125-0.2 m)
  expert_walk_upper_uniform:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config:
      iterations: 400
      env:
        curriculum: false
        rewards: *light_limits
  #
  # Item 1 from scratch with the same change: laptop.yaml's walk expert recipe on the whole walk range, 600 iterations (~20 min on 2
  # idle cores at session 2's 3.9k steps/s)
  expert_walk_scratch_limits:
    kind: expert
    threads: 1
    config:
      iterations: 600
      env:
        difficulty_ranges: {walk: [0.0, 1.0]}
        rewards: *light_limits
  # The limit penalties on the whole walk range, where the pipelines' walk expert works: the committed walk expert
  # continued 250 iterations as laptop.yaml trains it, and with the two penalties at 1/10
  expert_walk_full:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config:
      iterations: 250
      env: {difficulty_ranges: {walk: [0.0, 1.0]}}
  expert_walk_full_limits:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config:
      iterations: 250
      env:
        difficulty_ranges: {walk: [0.0, 1.0]}
        rewards: *light_limits
  evaluate_walk_full:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${expert_walk_full}", "${expert_walk_full_limits}"]}
    config: {terrains: [walk], difficulty: 0.3, episodes: 128, num_envs: 128}
  # the stopped runs' checkpoints were evaluated from copies with `parkour evaluate` (experiments/results-history.md)
  evaluate_walk_top:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${expert_walk_upper_uniform}", "${expert_walk_scratch_limits}"]}
    config: {terrains: [walk], difficulty: 0.9, episodes: 1000, num_envs: 250}
  evaluate_walk_range:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${expert_walk_upper_uniform}", "${expert_walk_scratch_limits}"]}
    config: {terrains: [walk], difficulty: 0.3, episodes: 128, num_envs: 128}
