# Session 4 of issue 5: continue the committed laptop experts (checkpoints/, made by laptop_walk.yaml and
# laptop.yaml) with what session 3 found, add a low-wall expert (started from climb, as the paper does), and run
# distill -> fine-tune -> evaluate on the result. Same robot, terminations and reward shaping as laptop.yaml.
# Changes against laptop.yaml, each measured in experiments/results-history.md ("Session 4"):
#   - continued experts: std after init_from 0.15 and entropy_coef 0 (their std had grown back to 0.23-0.29 and the
#     mean trailed the sampled actions); it helped jump at 0.1, made climb worse; low wall did not learn
#   - distillation at 4 epochs of 3 truncated-BPTT windows (8 steps) per iteration: 12 optimizer steps, not 1
#   - fine-tuning starts robots on rows 0-4: on row 0 alone the foundation never succeeded
name: laptop_continue
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  expert:
    num_envs: 256
    iterations: 300
    init_from_std: 0.15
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
      init_std: 0.5
      desired_kl: 0.04
      entropy_coef: 0.0
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]
  distill:
    env: &env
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
      # robots start on rows 0-4 (legged_gym's max_init_terrain_level 5 of 10): on row 0 alone the foundation
      # succeeded in 0 of 131 episodes (it does 22-34 % on walk at 0.3), so PPO saw no success to build on
      initial_max_row: 4
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        weights: {termination: 0.0}

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  jump_start: {kind: import, config: {path: ../../checkpoints/lt_expert_jump}}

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
  # the jump expert stood 0.3 m short of the target at difficulty 0 (it braked early for the exploration term's
  # full-speed-until-the-success-radius reference): that reference now slows down over the last metre
  expert_jump3:
    kind: expert
    config:
      terrains: {jump: 1.0}
      iterations: 150
      init_from_std: null
      env: {difficulty_ranges: {jump: [0.0, 0.3]}, rewards: {brake_distance: 1.0}}
    inputs: {init_from: "${expert_jump2}"}

  # the student distils the committed experts (they beat the continued ones: experiments/results-history.md), with rsl_rl's
  # DAgger at 12 optimizer steps an iteration (the distill default since session 4)
  distill:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump_start}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
      num_envs: 128
      iterations: 250
      action_noise_std: 0.2
  finetune:
    kind: finetune
    inputs: {start: "${distill}"}
    config:
      terrains: {walk: 0.3, climb: 0.2, jump: 0.2, parkour_line: 0.15, scan: 0.15}
      num_envs: 128
      critic_warmup_iterations: 15
      iterations: 80
      learning_rate: 1.0e-4
      init_std: 0.15

  finetune_down_stones_mix:
    kind: finetune
    inputs: {start: "${finetune}"}
    config:
      terrains: {walk: 0.25, climb: 0.15, jump: 0.15, parkour_line: 0.15, scan: 0.1, climb_down_stones: 0.2}
      num_envs: 128
      critic_warmup_iterations: 5
      iterations: 30
      learning_rate: 1.0e-4
      init_std: 0.15
  finetune_down_stones_alone:
    kind: finetune
    inputs: {start: "${finetune}"}
    config:
      terrains: {climb_down_stones: 1.0}
      num_envs: 128
      critic_warmup_iterations: 5
      iterations: 30
      learning_rate: 1.0e-4
      init_std: 0.15

  # more of what moved: run after the fine-tuning chain (stages start in this order)
  expert_jump4:  # jump2 improved at 0.1 (8 -> 27 %): 300 more
    kind: expert
    config: {terrains: {jump: 1.0}, env: {difficulty_ranges: {jump: [0.0, 0.3]}}}
    inputs: {init_from: "${expert_jump2}"}
  expert_jump5:  # jump4: 55 / 53 / 48 % at difficulty 0 / 0.1 / 0.2; 300 more (run standalone, experiments/results-history.md)
    kind: expert
    config: {terrains: {jump: 1.0}, env: {difficulty_ranges: {jump: [0.0, 0.3]}}}
    inputs: {init_from: "${expert_jump4}"}
  expert_low_wall2:  # no success in 300 iterations: 250 more from where it stopped
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 250, init_from_std: null,
             env: {difficulty_ranges: {low_wall: [0.0, 0.3]}}}
    inputs: {init_from: "${expert_low_wall}"}
  # started from walk, the scan's input weights at zero
  expert_tables_scan:
    kind: expert
    config:
      terrains: {tables: 1.0}
      actor_obs: [proprio, command, elevation_fine, scan]
      iterations: 350
      init_from_std: 0.2
      ppo: {entropy_coef: 0.001}
      env: {difficulty_ranges: {tables: [0.0, 0.5]}}
    inputs: {init_from: "${walk_start}"}

  # the same with half the action noise while collecting: the foundation's mean trailed its noisy self on climb
  distill_noise01:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump_start}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
      num_envs: 128
      iterations: 250
      action_noise_std: 0.1

  # the chain again with the improved jump expert as the jump teacher (run standalone, experiments/results-history.md)
  distill2:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${expert_jump5}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
      num_envs: 128
      iterations: 250
      action_noise_std: 0.2
  finetune2:
    kind: finetune
    inputs: {start: "${distill2}"}
    config:
      terrains: {walk: 0.3, climb: 0.2, jump: 0.2, parkour_line: 0.15, scan: 0.15}
      num_envs: 128
      critic_warmup_iterations: 15
      iterations: 80
      learning_rate: 1.0e-4
      init_std: 0.15

  evaluate2:  # the second chain beside the first (run standalone, experiments/results-history.md)
    kind: evaluate
    inputs:
      policies: ["${expert_jump5}", "${distill}", "${distill2}", "${finetune}", "${finetune2}"]
    config:
      terrains: [walk, climb, jump, tables, parkour_line]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15}
      episodes: 40
      num_envs: 40

  # Table 3 where the experts succeed: walk at 0.3, the obstacles a third into their laptop ranges
  evaluate:
    kind: evaluate
    inputs:
      policies: ["${walk_start}", "${climb_start}", "${jump_start}", "${expert_jump2}", "${expert_jump4}",
                 "${expert_low_wall2}", "${expert_tables_scan}", "${distill}", "${distill_noise01}", "${finetune}",
                 "${finetune_down_stones_mix}", "${finetune_down_stones_alone}"]
    config:
      terrains: [walk, climb, jump, low_wall, parkour_line, scan, climb_down_stones, rock_pile, tables]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, jump: 0.1, low_wall: 0.1, parkour_line: 0.1, climb_down_stones: 0.1,
                           rock_pile: 0.1, tables: 0.15}
      episodes: 40
      num_envs: 40
