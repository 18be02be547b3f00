# Session 5 of issue 5: the third obstacle expert (stepping stones) and one more jump continuation, on documented
# laptop-scale ranges, from the committed experts (checkpoints/). Same robot, terminations and reward shaping as
# laptop_continue.yaml, whose defaults this file repeats (a pipeline file stands alone).
#   - stepping stones: the walk expert does not move on them at all (0 % at difficulty 0, 0.8 m stones with 5 cm
#     gaps: it times out 4.7 m from the target, experiments/results-history.md); started from walk at std 0.2, as laptop.yaml
#     starts its obstacle experts; range 0-0.3 = stones 0.80-0.65 m, gaps 0.05-0.14 m, height jitter up to 3 cm
#   - jump: jump5 (69 / 75 / 47 % at 0 / 0.1 / 0.2) continued on gaps up to difficulty 0.2 (0.10-0.28 m)
name: laptop_experts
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
      difficulty_ranges: &laptop_ranges  # the experts' training ranges
        climb: [0.0, 0.3]
        jump: [0.0, 0.2]
        stepping_stones: [0.0, 0.3]
        low_wall: [0.0, 0.3]
        parkour_line: [0.0, 0.3]
        climb_down_stones: [0.0, 0.3]
  finetune:
    env:
      <<: *env
      initial_max_row: 4  # as laptop_continue.yaml: on row 0 alone the foundation never succeeded
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        weights: {termination: 0.0}

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  jump5_start: {kind: import, config: {path: ../../checkpoints/lt_expert_jump5}}

  expert_stones:
    kind: expert
    config:
      terrains: {stepping_stones: 1.0}
      init_from_std: 0.2
      ppo: {entropy_coef: 0.001}
      env: {difficulty_ranges: {stepping_stones: [0.0, 0.3]}}
    inputs: {init_from: "${walk_start}"}
  expert_jump6:
    kind: expert
    config: {terrains: {jump: 1.0}, env: {difficulty_ranges: {jump: [0.0, 0.2]}}}
    inputs: {init_from: "${jump5_start}"}

  # A/B of ppo.mixed_precision (bf16 update, ~1.5x faster): laptop.yaml's climb expert, 150 iterations each way,
  # the same seed; compare the curves and the evaluation (experiments/results-history.md)
  climb_fp32:
    kind: expert
    config:
      terrains: {climb: 1.0}
      iterations: 150
      init_from_std: 0.2
      ppo: {entropy_coef: 0.001}
      env: {difficulty_ranges: {climb: [0.0, 0.3]}}
    inputs: {init_from: "${walk_start}"}
  climb_bf16:
    kind: expert
    config:
      terrains: {climb: 1.0}
      iterations: 150
      init_from_std: 0.2
      ppo: {entropy_coef: 0.001, mixed_precision: true}
      env: {difficulty_ranges: {climb: [0.0, 0.3]}}
    inputs: {init_from: "${walk_start}"}
  climb_fp32_seed1:  # the same pair with another seed
    kind: expert
    config:
      seed: 1
      terrains: {climb: 1.0}
      iterations: 150
      init_from_std: 0.2
      ppo: {entropy_coef: 0.001}
      env: {difficulty_ranges: {climb: [0.0, 0.3]}}
    inputs: {init_from: "${walk_start}"}
  climb_bf16_seed1:
    kind: expert
    config:
      seed: 1
      terrains: {climb: 1.0}
      iterations: 150
      init_from_std: 0.2
      ppo: {entropy_coef: 0.001, mixed_precision: true}
      env: {difficulty_ranges: {climb: [0.0, 0.3]}}
    inputs: {init_from: "${walk_start}"}

  # the walk expert on the upper half of its range only (stairs 0.11-0.20 m, slopes 0.22-0.40 rad): it reached
  # 9 % at difficulty 0.6 and 0 % at 0.9 on the full-range curriculum, whose robots rarely got that far up
  expert_walk_hard:
    kind: expert
    config:
      terrains: {walk: 1.0}
      iterations: 400
      init_from_std: 0.2
      ppo: {entropy_coef: 0.001}
      env: {difficulty_ranges: {walk: [0.4, 1.0]}}
    inputs: {init_from: "${walk_start}"}
  expert_stones2:  # success was still rising (0.09 at iteration 225 of 300): 500 more from where it stopped
    kind: expert
    config:
      terrains: {stepping_stones: 1.0}
      iterations: 500
      init_from_std: null
      ppo: {entropy_coef: 0.001}
      env: {difficulty_ranges: {stepping_stones: [0.0, 0.3]}}
    inputs: {init_from: "${expert_stones}"}
  expert_stones3:  # 56 % at difficulty 0 after stones2 (training success 0.3-0.4, still rising): 500 more
    kind: expert
    config:
      terrains: {stepping_stones: 1.0}
      iterations: 500
      init_from_std: null
      ppo: {entropy_coef: 0.001}
      env: {difficulty_ranges: {stepping_stones: [0.0, 0.3]}}
    inputs: {init_from: "${expert_stones2}"}

  # the chain with the session's experts: the committed walk and climb experts, jump6 and the stones expert
  distill3:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${expert_jump6}", "${expert_stones2}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0, stepping_stones: 1.0}
      num_envs: 128
      iterations: 250
      action_noise_std: 0.2
  finetune3:
    kind: finetune
    inputs: {start: "${distill3}"}
    config:
      terrains: {walk: 0.25, climb: 0.2, jump: 0.2, stepping_stones: 0.1, parkour_line: 0.15, scan: 0.1}
      num_envs: 128
      critic_warmup_iterations: 15
      iterations: 80
      learning_rate: 1.0e-4
      init_std: 0.15
  # Table 3: walk at 0.3, each obstacle where its expert is at 80 % or more (climb, jump 0.1; stones 0)
  evaluate3:
    kind: evaluate
    inputs:
      policies: ["${walk_start}", "${climb_start}", "${expert_jump6}", "${expert_stones2}", "${expert_stones3}",
                 "${expert_walk_hard}", "${distill3}", "${finetune3}"]
    config:
      terrains: [walk, climb, jump, stepping_stones, tables, rock_pile, low_wall, parkour_line, scan,
                 climb_down_stones]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, jump: 0.1, stepping_stones: 0.0, low_wall: 0.1, parkour_line: 0.1,
                           climb_down_stones: 0.1, rock_pile: 0.1, tables: 0.15}
      episodes: 64
      num_envs: 64

  # distill3 (four experts) did not transfer (0 % deterministic on walk, climb and jump; imitation loss 0.09 vs
  # session 4's 0.015): the three experts without stepping stones, for comparison
  distill4:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${expert_jump6}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
      num_envs: 128
      iterations: 250
      action_noise_std: 0.2
  evaluate4:
    kind: evaluate
    inputs: {policies: ["${expert_jump6}", "${expert_stones3}", "${distill3}", "${distill4}"]}
    config:
      terrains: [walk, climb, jump, stepping_stones, tables, parkour_line]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, jump: 0.1, stepping_stones: 0.0, parkour_line: 0.1, tables: 0.15}
      episodes: 64
      num_envs: 64

  # the same at a third of the learning rate
  distill5:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${expert_jump6}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
      num_envs: 128
      iterations: 250
      action_noise_std: 0.2
      distill: {learning_rate: 3.0e-4}
  evaluate5:
    kind: evaluate
    inputs: {policies: ["${distill4}", "${distill5}"]}
    config:
      terrains: [walk, climb, jump, tables, parkour_line]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15}
      episodes: 64
      num_envs: 64
