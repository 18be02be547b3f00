# The fourth round: climb down, the expert still short of 80 % (58 % at difficulty 0), two ways at once.
#   - climb_down5: on from the committed climb_down3 at the fixed floor rate (1e-5) its first rounds had in effect;
#     for trained experts continued at laptop scale the floor rate did better than the schedule's on four terrains
#     of five (stand.yaml)
#   - climb_down_fresh: from the walk expert again, as the first round did, now at the KL schedule's rate
# Run each stage in a process of its own:
#   PARKOUR_HOME=/tmp/floor parkour pipeline run experiments/nine_experts/floor_rate.yaml --stage NAME
# Measured (`parkour evaluate` of the packed experts, 64 roll-outs a cell, mean actions, at difficulty 0 / 0.1 /
# 0.2): climb_down5 42 / 33 / 12 %, climb_down_fresh 14 / 28 / 27 %, against climb_down3's 58 / 58 / 9 % in the
# same call; climb_down6 69 / 64 / 22 % against climb_down3's 53 / 55 / 8 %: committed as lt_expert_climb_down6.
name: nine_experts_floor_rate
name_prefix: lt_
executor: {kind: local, threads: 1}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  expert:
    num_envs: 256
    iterations: 500
    init_from_std: null
    checkpoint_every: 25
    eval_episodes: 0
    env:
      num_rows: 10
      difficulty_ranges: {climb_down: [0.0, 0.3]}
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
  climb_down_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down3}}

  expert_climb_down5:
    kind: expert
    config: {terrains: {climb_down: 1.0}, ppo: {schedule: fixed, learning_rate: 1.0e-5}}
    inputs: {init_from: "${climb_down_start}"}
  expert_climb_down_fresh:
    kind: expert
    config: {terrains: {climb_down: 1.0}, init_from_std: 0.2}
    inputs: {init_from: "${walk_start}"}
  # the committed experts succeed more often with sampled actions than with their mean (climb_down3 at difficulty 0:
  # 73 % sampled, 58 % mean): on from climb_down3 at a small action std, so that training acts nearly as the mean does
  expert_climb_down6:
    kind: expert
    config: {terrains: {climb_down: 1.0}, iterations: 300, init_from_std: 0.08,
             ppo: {schedule: fixed, learning_rate: 1.0e-5}}
    inputs: {init_from: "${climb_down_start}"}
