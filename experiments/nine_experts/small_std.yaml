# The fifth round: the small-action-std recipe that lifted climb down (climb_down6: 300 iterations from climb_down3
# at std 0.08 and a fixed 1e-5; 69 / 64 / 22 % against 53 / 55 / 8 % at difficulty 0 / 0.1 / 0.2) applied to the
# experts still short of 80 % or on a narrow range: climb down again (on from climb_down6), rock pile (80 % at 0,
# 34 % at 0.1), low wall (86 % at 0, 3 % at 0.1) and tables (6 % at 0.45), each from its committed expert.
# Run each stage in a process of its own:
#   PARKOUR_HOME=/tmp/smallstd parkour pipeline run experiments/nine_experts/small_std.yaml --stage NAME
# Measured (`parkour evaluate` of the packed expert beside its start and the walk expert, 64 roll-outs a cell, mean
# actions, at difficulty 0 / 0.1 / 0.2): climb_down7 56 / 58 / 23 % against climb_down6's 70 / 62 / 22 %; rock_pile5
# 83 / 52 / 8 % against rock_pile2's 72 / 48 / 6 % (committed as lt_expert_rock_pile5); low_wall4 3 / 20 / 0 % against
# low_wall2's 84 / 0 / 2 % (its training success collapsed after iteration ~120); climb_down8 77 / 78 / 41 % and
# 67 / 77 / 31 % in two calls against climb_down6's 67 / 78 / 17 and 75 / 73 / 22 % (committed as
# lt_expert_climb_down8); climb_down9 6 / 6 / 6 %; low_wall5 3 / 36 % at 0 / 0.1 (low_wall2 78 / 0 %); tables5
# 2 / 2 / 34 % at 0 / 0.25 / 0.45 (tables2 84 / 84 / 3 %): neither committed; from climb_down8, climb_down10
# 86 / 94 / 41 % and climb_down11 84 / 89 / 72 % against climb_down8's 72 / 80 / 42 % (committed as
# lt_expert_climb_down11); low_wall6 0 / 11 % and low_wall8 0 / 9 % at 0 / 0.1 against low_wall2's 73 / 2 %, both
# walking past the goal (scripts/episode_ends.py): not committed.
name: nine_experts_small_std
name_prefix: lt_
executor: {kind: local, threads: 1}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  expert:
    num_envs: 256
    iterations: 300
    init_from_std: 0.08
    checkpoint_every: 25
    eval_episodes: 0
    env:
      num_rows: 10
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
    ppo:
      schedule: fixed
      learning_rate: 1.0e-5
      init_std: 0.5
      desired_kl: 0.04
      entropy_coef: 0.001
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]

stages:
  climb_down_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down6}}
  rock_pile_start: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile2}}
  low_wall_start: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall2}}
  tables_start: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  climb_down8_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down8}}

  expert_climb_down7:
    kind: expert
    config: {terrains: {climb_down: 1.0}, env: {difficulty_ranges: {climb_down: [0.0, 0.3]}}}
    inputs: {init_from: "${climb_down_start}"}
  expert_rock_pile5:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, env: {difficulty_ranges: {rock_pile: [0.0, 0.3]}}}
    inputs: {init_from: "${rock_pile_start}"}
  expert_low_wall4:
    kind: expert
    config: {terrains: {low_wall: 1.0}, env: {difficulty_ranges: {low_wall: [0.0, 0.3]}}}
    inputs: {init_from: "${low_wall_start}"}
  # climb_down6 times out 0.26-0.33 m from the target in 28 % of its roll-outs at difficulty 0
  # (scripts/episode_ends.py), just outside the 0.25 m radius where `stand_at_target` starts charging its pose:
  # the same at a fifth of that weight
  expert_climb_down8:
    kind: expert
    config: {terrains: {climb_down: 1.0},
             env: {difficulty_ranges: {climb_down: [0.0, 0.3]}, rewards: {weights: {stand_at_target: -0.1}}}}
    inputs: {init_from: "${climb_down_start}"}
  # and without the term: is the pose penalty inside the radius what holds it back?
  expert_climb_down9:
    kind: expert
    config: {terrains: {climb_down: 1.0},
             env: {difficulty_ranges: {climb_down: [0.0, 0.3]}, rewards: {weights: {stand_at_target: 0.0}}}}
    inputs: {init_from: "${climb_down_start}"}
  # low_wall4 collapsed once its curriculum reached the 0.16-0.2 m walls: the same on half the range
  expert_low_wall5:
    kind: expert
    config: {terrains: {low_wall: 1.0}, env: {difficulty_ranges: {low_wall: [0.0, 0.15]}}}
    inputs: {init_from: "${low_wall_start}"}
  expert_tables5:
    kind: expert
    config: {terrains: {tables: 1.0}, env: {difficulty_ranges: {tables: [0.0, 0.5]}}}
    inputs: {init_from: "${tables_start}"}
  # climb_down8 still stops a median 0.28 m short: twice the position reward of the last second, or that reward
  # over the last two seconds
  expert_climb_down10:
    kind: expert
    config: {terrains: {climb_down: 1.0}, env: {difficulty_ranges: {climb_down: [0.0, 0.3]},
                                                rewards: {weights: {stand_at_target: -0.1, track_position: 20.0}}}}
    inputs: {init_from: "${climb_down8_start}"}
  expert_climb_down11:
    kind: expert
    config: {terrains: {climb_down: 1.0}, env: {difficulty_ranges: {climb_down: [0.0, 0.3]},
                                                rewards: {weights: {stand_at_target: -0.1}, tracking_window_s: 2.0}}}
    inputs: {init_from: "${climb_down8_start}"}
  # climb_down11's recipe (the position and heading rewards over the last 2 s, stand_at_target at a fifth) for the
  # low wall on half its range, where low_wall5 learned the 0.15 m walls and lost the 0.10 m one
  expert_low_wall6:
    kind: expert
    config: {terrains: {low_wall: 1.0}, env: {difficulty_ranges: {low_wall: [0.0, 0.15]},
                                              rewards: {weights: {stand_at_target: -0.1}, tracking_window_s: 2.0}}}
    inputs: {init_from: "${low_wall_start}"}
  # low_wall5 and low_wall6 fail at the easiest wall too (scripts/episode_ends.py, difficulty 0: 90 % time out
  # 0.5-0.7 m past the goal, creeping at 0.2 m/s): is it `dont_wait`, which charges standing at the target, that
  # keeps them at its speed? low_wall6 with the target exempt (it is not: low_wall8 walks past as far)
  expert_low_wall8:
    kind: expert
    config: {terrains: {low_wall: 1.0}, env: {difficulty_ranges: {low_wall: [0.0, 0.15]},
                                              rewards: {weights: {stand_at_target: -0.1}, tracking_window_s: 2.0,
                                                        dont_wait_at_target: false}}}
    inputs: {init_from: "${low_wall_start}"}
