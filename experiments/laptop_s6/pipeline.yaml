# Session 6 of issue 5: distillation that lasts. Session 5's students (250 DAgger iterations of 128 envs with the
# 87 %-jumping jump6 teacher) reached 0-12 % where their experts are at 60-97 %. Here the same three experts
# (walk, climb, jump6: each >= 80 % on its laptop range but walk) are distilled four times longer at a learning rate
# between session 5's two, beside a walk-only student with the same settings: if that one matches its expert and
# the three-expert one does not, the gap is the multi-expert mix, not the student's view of the terrain.
# Then fine-tuning from those students (reward and step size), stages added as the results came in (each block says
# why); results in experiments/results-history.md ("Session 6").
name: laptop_s6
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  distill:
    num_envs: 128
    action_noise_std: 0.2
    checkpoint_every: 25
    distill: {learning_rate: 5.0e-4}
    env: &env
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3]}
  finetune:  # every fine-tuning here: 15 warm-up + 80 PPO iterations, 10x below the experts' learning rate
    num_envs: 128
    critic_warmup_iterations: 15
    iterations: 80
    learning_rate: 1.0e-4
    init_std: 0.15
    env:
      <<: *env
      initial_max_row: 4
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        weights: {termination: 0.0}
  evaluate:
    difficulty: 0.3

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  jump6_start: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}

  distill6:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
      iterations: 1000
  distill_walk:
    kind: distill
    inputs: {experts: ["${walk_start}"]}
    config:
      terrains: {walk: 1.0}
      iterations: 500

  # the walk-only student beside its expert, then fine-tuned from it: sessions 4 and 5 fine-tuned students at 0-22 %
  # and both collapsed (training success 0.12 -> 0.02); does PPO fine-tuning hold from a student that walks?
  finetune_walk:
    kind: finetune
    inputs: {start: "${distill_walk}"}
    config:
      terrains: {walk: 1.0}
  evaluate_walk:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${distill_walk}", "${finetune_walk}"]}
    config:
      terrains: [walk]
      episodes: 128
      num_envs: 64

  # Table 3 for the three-expert student (walk 0.3; climb and jump at 0.1, where their experts are at >= 80 %)
  evaluate6:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${climb_start}", "${jump6_start}", "${distill_walk}", "${distill6}"]}
    config:
      terrains: [walk, climb, jump, tables, parkour_line]
      terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15}
      episodes: 64
      num_envs: 64

  # finetune_walk lost ground (training success 0.42-0.63 in the warm-up, 0.20-0.38 after): its reward was not the
  # experts'. The experts trained with velocity_to_target shaping and penalties from 0.1x, both faded by success
  # (laptop_experts.yaml); the fine-tuning above had no shaping and full penalties from its first step. The same
  # fine-tuning under the experts' reward:
  finetune_walk2:
    kind: finetune
    inputs: {start: "${distill_walk}"}
    config:
      terrains: {walk: 1.0}
      env:
        rewards: &expert_rewards
          only_positive: true
          unclipped: [termination, dont_wait, stand_at_target]
          exploration_fade_success: 1.0
          penalty_start_scale: 0.1
          weights: {velocity_to_target: 3.0, termination: 0.0}
  evaluate_walk2:
    kind: evaluate
    inputs: {policies: ["${distill_walk}", "${finetune_walk2}"]}
    config:
      terrains: [walk]
      episodes: 128
      num_envs: 64

  # finetune_walk2 held longer but its mean step reward still fell after iteration ~25 (0.08 -> 0.04-0.06): PPO lowering its
  # own objective. The same with rsl_rl's adaptive schedule (KL target 0.01, starting at 1e-4): if the step size is
  # the problem, the learning rate it settles at says by how much
  finetune_walk3:
    kind: finetune
    inputs: {start: "${distill_walk}"}
    config:
      terrains: {walk: 1.0}
      ppo: {schedule: adaptive, desired_kl: 0.01}
      env: {rewards: *expert_rewards}
  evaluate_walk3:
    kind: evaluate
    inputs: {policies: ["${distill_walk}", "${finetune_walk3}"]}
    config:
      terrains: [walk]
      episodes: 128
      num_envs: 64

  # distill6 walks (50 % against its expert's 66) and runs the unseen parkour line (75 %, every expert 0-3 %), but
  # climbs and jumps only with its collection noise (climb 3 % mean, 73 % sampled): the paper's fine-tuning, with
  # what finetune_walk3 found (the experts' reward, KL-adaptive steps)
  finetune6:
    kind: finetune
    inputs: {start: "${distill6}"}
    config:
      terrains: {walk: 0.3, climb: 0.25, jump: 0.25, parkour_line: 0.2}
      ppo: {schedule: adaptive, desired_kl: 0.01}
      env: {rewards: *expert_rewards}
  evaluate6b:
    kind: evaluate
    inputs: {policies: ["${distill6}", "${finetune6}"]}
    config:
      terrains: [walk, climb, jump, tables, parkour_line]
      terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15}
      episodes: 64
      num_envs: 64
