# The walk expert below 80 %: `scripts/episode_ends.py checkpoints/lt_expert_walk_tuned walk 0.0 64` found 44 %
# success and 48 % of the roll-outs timing out a median 0.42 m from the target, just outside the 0.25 m success
# radius: climb down's old habit, which the position and heading rewards over the last 2 s cured there
# (lt_expert_climb_down11). Two arms from the committed walk expert on walk's lower range, difficulty 0-0.3
# (0.02-0.03 m roughness, 0.10-0.19 rad slopes, 0.05-0.095 m steps), 300 iterations each:
#   - walk_window: that cure (2-s window, stand_at_target at -0.1) with the walk expert's recipe (its std kept,
#     the KL-adaptive rate)
#   - walk_window_small_std: the same with climb_down11's small-std recipe (std 0.08, a fixed 1e-5)
# At difficulty 0 / 0.15 / 0.3 (64 roll-outs, one call each): walk_window 81 / 55 / 52 %, walk_window_small_std
# 64 / 81 / 52 %, the walk expert 48 / 73 / 61 %. Then, as a fixed 1e-4 steadied the low wall (low_wall13), the
# window at a fixed 1e-4: from walk_window (walk_window_fixed2) and from the walk expert (walk_window_fixed).
# All five in one call per difficulty, 128 roll-outs (experiments/nine_experts/ranges.py --terrain walk): the walk
# expert 48 / 84 / 69 %, walk_window 86 / 69 / 43 %, walk_window_small_std 69 / 84 / 59 %, walk_window_fixed
# 84 / 90 / 77 % (committed as lt_expert_walk_window_fixed), walk_window_fixed2 64 / 80 / 65 %
# Run each stage in a process of its own:
#   PARKOUR_HOME=/tmp/walk parkour pipeline run experiments/nine_experts/walk.yaml --stage NAME
name: nine_experts_walk
name_prefix: lt_
executor: {kind: local, threads: 1}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  expert:
    num_envs: 256
    iterations: 300
    init_from_std: null
    checkpoint_every: 25
    eval_episodes: 0
    env:
      num_rows: 10
      difficulty_ranges: {walk: [0.0, 0.3]}
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0, stand_at_target: -0.1}
        tracking_window_s: 2.0
    ppo:
      init_std: 0.5
      desired_kl: 0.04
      entropy_coef: 0.001
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  expert_walk_window:
    kind: expert
    config: {terrains: {walk: 1.0}}
    inputs: {init_from: "${walk_start}"}
  expert_walk_window_small_std:
    kind: expert
    config: {terrains: {walk: 1.0}, init_from_std: 0.08, ppo: {schedule: fixed, learning_rate: 1.0e-5}}
    inputs: {init_from: "${walk_start}"}
  expert_walk_window_fixed:
    kind: expert
    config: {terrains: {walk: 1.0}, ppo: &fixed_rate {schedule: fixed, learning_rate: 1.0e-4}}
    inputs: {init_from: "${walk_start}"}
  expert_walk_window_fixed2:
    kind: expert
    config: {terrains: {walk: 1.0}, ppo: *fixed_rate}
    inputs: {init_from: "${expert_walk_window}"}
