# Session 11 of issue 5: repeated fine-tuning on climb down on stones, on the terrain as it should have been. Its
# stones were drawn into the height field, so every 5-8 cm gap was a V groove that held the feet (the bug that
# stepping stones had until session 5); now they are boxes. The student fine-tuned at sigma 0.1 scored 1.6 % on the
# old terrain at difficulty 0, 31 % on the new one (scripts/episode_ends.py, 64 roll-outs). Session 9's two arms
# again, the same recipe, from the same student: the new terrain in the old mix, and alone. Results in
# experiments/results-history.md ("Session 11").
name: laptop_s11
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  finetune:  # laptop_s9's finetune_std10 recipe
    num_envs: 128
    critic_warmup_iterations: 15
    iterations: 120
    learning_rate: 1.0e-4
    init_std: 0.1
    ppo: {schedule: adaptive, desired_kl: 0.01}
    env:
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3], climb_down_stones: [0.0, 0.3]}
      initial_max_row: 4
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: null
        penalty_start_scale: 0.0
        weights: {velocity_to_target: 3.0, termination: 0.0}
  expert:  # laptop_s10's (laptop.yaml's expert block), on the new terrain
    num_envs: 256
    iterations: 400
    init_from_std: 0.2
    checkpoint_every: 25
    eval_episodes: 0
    terrains: {climb_down_stones: 1.0}
    env:
      num_rows: 10
      difficulty_ranges: {climb_down_stones: [0.0, 0.3]}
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
    difficulty: 0.3
    terrains: [climb_down_stones, walk, climb, jump, parkour_line, tables, stepping_stones]
    terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15, stepping_stones: 0.0,
                         climb_down_stones: 0.0}
    episodes: 64
    num_envs: 64
    max_envs: 64

stages:
  distill6_det_start: {kind: import, config: {path: ../../checkpoints/lt_distill6_det}}
  finetune_std10_start: {kind: import, config: {path: ../../checkpoints/lt_finetune_std10}}

  finetune_stones_mix:
    kind: finetune
    threads: 1  # the two arms side by side
    inputs: {start: "${finetune_std10_start}"}
    config: &mix {terrains: {walk: 0.2, climb: 0.2, jump: 0.1, parkour_line: 0.1, climb_down_stones: 0.4}}
  finetune_stones_alone:
    kind: finetune
    threads: 1  # the two arms side by side
    inputs: {start: "${finetune_std10_start}"}
    config: {terrains: {climb_down_stones: 1.0}}
  evaluate_stones:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_std10_start}", "${finetune_stones_mix}",
                        "${finetune_stones_alone}"]}
  # climb down on stones @ 0 (128 roll-outs): std10 26.6, mix 6.2, alone 25.0 %; the mix lost walk (62 -> 9 %) and
  # tables (94 -> 5 %), alone kept walk (75 %) and lost tables (39 %)

  # The new terrain alone, 120 iterations more from where it stopped; and jump alone from the sigma 0.1 student:
  # does RL teach the student the jump (1.6 % at difficulty 0.1) when it is all it trains on? At the gap the student
  # steps into it and drops to a crouch (base 0.5 -> 0.2 m) it does not get up from; the jump expert does not.
  finetune_stones_alone_more:
    kind: finetune
    threads: 1
    inputs: {start: "${finetune_stones_alone}"}
    config: {terrains: {climb_down_stones: 1.0}}
  finetune_jump_alone:
    kind: finetune
    threads: 1
    inputs: {start: "${finetune_std10_start}"}
    config: {terrains: {jump: 1.0}}
  evaluate_more:
    kind: evaluate
    inputs: {policies: ["${finetune_stones_alone_more}", "${finetune_jump_alone}"]}
  # stones_alone_more: climb down on stones 39.1 % (128 roll-outs), walk 58, tables 95 %. jump_alone: jump 0 %,
  # training success 0.21 -> 0.07 as the curriculum sank to row 0, every other terrain lost (walk 16 %)
  # 240 more on the new terrain alone
  finetune_stones_alone_long:
    kind: finetune
    inputs: {start: "${finetune_stones_alone_more}"}
    config: {terrains: {climb_down_stones: 1.0}, iterations: 240}
  evaluate_long:
    kind: evaluate
    inputs: {policies: ["${finetune_stones_alone_long}"]}
  # session 11: new terrain 33.6 % (128 roll-outs), walk 31 %; session 12's reruns at 1 and 2 threads collapsed
  # (training success 0.25 -> 0.06, new terrain 3-13 %): one draw from a wide spread

  # Is the terrain learnt with the expert's perception? The walk expert, PPO on the new terrain alone (an
  # expert the paper does not train: a diagnostic of the terrain, not a step of repeated fine-tuning)
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  expert_down_stones:
    kind: expert
    inputs: {init_from: "${walk_start}"}
  # 0 -> 40.6 % on climb down on stones @ 0 (128 roll-outs) in 400 iterations (16 min), training success still
  # rising (0.31 in the last 50); 400 more
  expert_down_stones_more:
    kind: expert
    inputs: {init_from: "${expert_down_stones}"}
  # 800 iterations (26 min): 60.2 % @ 0 (128 roll-outs), 1.6 % @ 0.1 (gaps wider than a foot); walk @ 0.1 81 -> 6 %

  # The mix lost the old skills faster than the new terrain alone, against the paper: both arms again, seed 1
  # (session 12)
  finetune_stones_mix_seed1:
    kind: finetune
    threads: 1
    inputs: {start: "${finetune_std10_start}"}
    config: {<<: *mix, seed: 1}
  finetune_stones_alone_seed1:
    kind: finetune
    threads: 1
    inputs: {start: "${finetune_std10_start}"}
    config: {seed: 1, terrains: {climb_down_stones: 1.0}}
  evaluate_seed1:
    kind: evaluate
    inputs: {policies: ["${finetune_stones_mix_seed1}", "${finetune_stones_alone_seed1}"]}
  # seed 1 (64 roll-outs): the mix new 31, walk 22, tables 6 %; alone new 50, walk 58, tables 56 %: as seed 0

  # Is it the mix, or the two terrains in it that the student fails on (climb 6 %, jump 0 %)? The new terrain with
  # the old terrains the student does (session 12)
  finetune_stones_mix_able:
    kind: finetune
    threads: 1
    inputs: {start: "${finetune_std10_start}"}
    config: &mix_able
      terrains: {walk: 0.2, tables: 0.15, stepping_stones: 0.15, parkour_line: 0.1, climb_down_stones: 0.4}
      env: {difficulty_ranges: {tables: [0.0, 0.3], stepping_stones: [0.0, 0.1]}}
  finetune_stones_mix_able_seed1:
    kind: finetune
    threads: 1
    inputs: {start: "${finetune_std10_start}"}
    config: {<<: *mix_able, seed: 1}
  evaluate_able:
    kind: evaluate
    inputs: {policies: ["${finetune_stones_mix_able}", "${finetune_stones_mix_able_seed1}"]}
  # 64 roll-outs, seeds 0 / 1: new terrain 28 / 6 % (128: 9 / 10), walk 11 / 75, tables 22 / 0, stepping stones
  # 6 / 11 %: the old skills go as in the first mix (mean over the six old terrains 8 / 17 %, alone 28 / 33 %)
