# The third round: what `dont_wait_at_target: false` does. `scripts/episode_ends.py` at difficulty 0 (64 roll-outs)
# found the committed climb-down, low-wall and tables experts timing out a median 0.32-0.39 m from the target in
# 34 / 22 / 17 % of their episodes; traced, several had reached it (0.03-0.17 m) and drifted off at 0.2-0.4 m/s in
# the last 1.5 s: Table 2's `dont_wait` charges standing at the target too. Each expert is trained on from the
# committed one with the penalty lifted inside the success radius; climb down and low wall also without (the
# control), so the change and the extra iterations are told apart. Run each stage in a process of its own:
#   PARKOUR_HOME=/tmp/stand parkour pipeline run experiments/nine_experts/stand.yaml --stage NAME
# The first rounds had trained at the KL schedule's floor rate (1e-5); these ran at the rate it sets. Measured
# (ranges.py 64, deterministic actions, at difficulty 0): climb down 3 % with the change, 30 % without (the start:
# 58 %), rock pile 38 % (80 %); beams 67 / 97 / 95 % at 0 / 0.1 / 0.2 (the start: 67 / 58 / 8 %), committed as
# lt_expert_beams3. Low wall and tables fell to 0-0.18 training success and were stopped at iteration ~140.
# rock_pile4, at the fixed floor rate: 80 / 55 / 12 % at 0 / 0.1 / 0.2 (the start: 80 / 34 / 9 %), not committed.
name: nine_experts_stand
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
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
        dont_wait_at_target: false
    ppo:
      init_std: 0.5
      desired_kl: 0.04
      entropy_coef: 0.001
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]

stages:
  climb_down_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down3}}
  tables_start: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  rock_pile_start: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile2}}
  low_wall_start: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall2}}
  beams_start: {kind: import, config: {path: ../../checkpoints/lt_expert_beams2}}

  expert_climb_down4:
    kind: expert
    config: {terrains: {climb_down: 1.0}, env: {difficulty_ranges: {climb_down: [0.0, 0.3]}}}
    inputs: {init_from: "${climb_down_start}"}
  expert_climb_down4_control:
    kind: expert
    config: {terrains: {climb_down: 1.0},
             env: {difficulty_ranges: {climb_down: [0.0, 0.3]}, rewards: {dont_wait_at_target: true}}}
    inputs: {init_from: "${climb_down_start}"}
  expert_low_wall3:
    kind: expert
    config: {terrains: {low_wall: 1.0}, env: {difficulty_ranges: {low_wall: [0.0, 0.3]}}}
    inputs: {init_from: "${low_wall_start}"}
  expert_low_wall3_control:
    kind: expert
    config: {terrains: {low_wall: 1.0},
             env: {difficulty_ranges: {low_wall: [0.0, 0.3]}, rewards: {dont_wait_at_target: true}}}
    inputs: {init_from: "${low_wall_start}"}
  expert_tables4:
    kind: expert
    config: {terrains: {tables: 1.0}, env: {difficulty_ranges: {tables: [0.0, 0.5]}}}
    inputs: {init_from: "${tables_start}"}
  expert_rock_pile3:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, env: {difficulty_ranges: {rock_pile: [0.0, 0.3]}}}
    inputs: {init_from: "${rock_pile_start}"}
  expert_beams3:
    kind: expert
    config: {terrains: {beams: 1.0}, env: {difficulty_ranges: {beams: [0.0, 0.3]}}}
    inputs: {init_from: "${beams_start}"}
  # rock pile again from the second round's expert, at the fixed rate the first rounds had in effect (1e-5)
  expert_rock_pile4:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, ppo: {schedule: fixed, learning_rate: 1.0e-5},
             env: {difficulty_ranges: {rock_pile: [0.0, 0.3]}, rewards: {dont_wait_at_target: true}}}
    inputs: {init_from: "${rock_pile_start}"}
