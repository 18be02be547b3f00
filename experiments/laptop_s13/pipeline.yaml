# Session 13 of issue 5: the walk expert at difficulty 0.9 again. `parkour video` shows the committed walk expert
# wedging its front legs at the first 0.185 m stair; without the roughness it still falls there (69 %), with the
# stairs at 0.05 m and the roughness at 0.9 it crosses but too slowly (77 % time out 0.9 m short). The walk expert
# is mostly a velocity tracker: `velocity_to_target` pays every step, and with gamma 0.99 (a horizon of ~2 s) a fall
# costs only the next ~2 s of it. Two continuations of it on the upper half of the walk range, side by side at one
# thread each: session 10's `expert_walk_upper` again (the baseline on this machine), and the same with gamma 0.995.
# Results in experiments/results-history.md ("Session 13").
name: laptop_s13
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  expert:  # laptop.yaml's expert block
    num_envs: 256
    iterations: 400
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
    threads: 1
    inputs: {init_from: "${walk_start}"}
  expert_walk_upper_gamma:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config: {ppo: {gamma: 0.995}}
  # gamma 0.995: 7.8 % at 0.9 against 5.5 % (128 roll-outs, within the noise), and lower at 0.3 / 0.6 (34 / 42 %
  # against 56 / 55 %). Does walk at 0.9 grow with more of the same? The baseline, and the same with the limit
  # penalties at 1/10 (session 10's fastest up the rows), run 1000 iterations; snapshots of their checkpoints at
  # 400 and 700 iterations (scripts/snapshot.py) are evaluated beside the finished runs.
  expert_walk_upper_long:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config: {iterations: 1000}
  expert_walk_upper_limits_long:
    kind: expert
    threads: 1
    inputs: {init_from: "${walk_start}"}
    config:
      iterations: 1000
      env:
        rewards: {weights: {torque_limit: -0.02, joint_velocity_limit: -0.1}}
  evaluate_walk_upper:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${expert_walk_upper}", "${expert_walk_upper_gamma}"]}
    config: {terrains: [walk], difficulty: 0.9, episodes: 128, num_envs: 128}
  # walk at 0.3 / 0.6 / 0.75 / 0.9 after 400, 700, 1000 iterations (128 roll-outs; 0.9 at 1000 over 1000): plain
  # 56 / 55 / 24 / 5.5, 23 / 31 / 21 / 4.7, 62 / 24 / 16 / 4.5; light limits 66 / 40 / 23 / 5.5, 77 / 45 / 29 / 9.4,
  # 76 / 62 / 28 / 8.5. The rows peak at 1.2-1.3 by iteration 300-500 and slip back to 0.75-0.94 in both.
  evaluate_walk_long:  # item 1's measure: difficulty 0.9 over 1000 roll-outs
    kind: evaluate
    inputs: {policies: ["${expert_walk_upper_long}", "${expert_walk_upper_limits_long}"]}
    config: {terrains: [walk], difficulty: 0.9, episodes: 1000, num_envs: 250}
  # The best of them (light limits, 1000 it) climbs the stairs with its front legs and hangs there pitched up until
  # it tips backwards: the hind legs never push it up. Its feet_force term (-1e-5 x the squared force above the
  # threshold) reads -0.021 a step over its last 100 iterations, as much as track_position earns (+0.021): a hard
  # push costs. 300 more iterations of it as it was trained, and the same with feet_force at 1/10.
  expert_walk_more:
    kind: expert
    threads: 1
    inputs: {init_from: "${expert_walk_upper_limits_long}"}
    config:
      iterations: 300
      env:
        rewards: {weights: {torque_limit: -0.02, joint_velocity_limit: -0.1}}
  expert_walk_more_feet:
    kind: expert
    threads: 1
    inputs: {init_from: "${expert_walk_upper_limits_long}"}
    config:
      iterations: 300
      env:
        rewards: {weights: {torque_limit: -0.02, joint_velocity_limit: -0.1, feet_force: -1.0e-6}}
  # walk at 0.9 over 256 (evaluate_walk_more): start 7.8, more 10.5, more_feet 9.8 %; rows 2.66 / 1.93 at the end
  evaluate_walk_more:
    kind: evaluate
    inputs: {policies: ["${expert_walk_upper_limits_long}", "${expert_walk_more}", "${expert_walk_more_feet}"]}
    config: {terrains: [walk], difficulty: 0.9, episodes: 256, num_envs: 256, max_envs: 256}
