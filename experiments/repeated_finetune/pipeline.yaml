# The paper's repeated fine-tuning figure at laptop scale: the new terrain, climb down on stones, learnt from scratch,
# from the distilled student (lt_distill6_det) and from the fine-tuned one (lt_finetune_std10); from the two
# students both with the paper's 3 % of new-terrain samples in the old fine-tuning mix and with the new terrain
# alone. Every arm: laptop_s11's recipe (128 envs, 15 critic warm-up + 120 PPO iterations, sigma 0.1, the task-only
# reward). `parkour report` draws success against iterations per arm (report.compare below) and the matrix gives the
# old terrains before and after; the fine-tuned student's two arms run again with seed 1. Results: docs/results.md
# ("Repeated fine-tuning on a new terrain").
name: repeated_finetune
name_prefix: rft_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  finetune:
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
  evaluate:
    difficulty: 0.3
    terrains: [climb_down_stones, walk, climb, jump, parkour_line, tables]
    terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15, climb_down_stones: 0.0}
    episodes: 32
    num_envs: 32
    max_envs: 32  # one policy per simulation: a start's cells do not move with the arms

stages:
  walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  jump: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  distilled: {kind: import, config: {path: ../../checkpoints/lt_distill6_det}}
  finetuned: {kind: import, config: {path: ../../checkpoints/lt_finetune_std10}}
  # an untrained student: one DAgger iteration at a vanishing learning rate only sets its input normaliser
  untrained:
    kind: distill
    inputs: {experts: ["${walk}", "${climb}", "${jump}"]}
    config: {terrains: {walk: 1.0, climb: 1.0, jump: 1.0}, num_envs: 64, iterations: 1,
             distill: {learning_rate: 1.0e-12}}

  scratch_alone:  # standard RL at the experts' rate and std
    kind: finetune
    inputs: {start: "${untrained}"}
    config: {terrains: {climb_down_stones: 1.0}, critic_warmup_iterations: 0, iterations: 135,
             learning_rate: 1.0e-3, init_std: 1.0}
  distilled_mix:
    kind: finetune
    inputs: {start: "${distilled}"}
    config: {terrains: &mix {walk: 0.29, climb: 0.24, jump: 0.24, parkour_line: 0.2, climb_down_stones: 0.03}}
  distilled_alone:
    kind: finetune
    inputs: {start: "${distilled}"}
    config: {terrains: {climb_down_stones: 1.0}}
  finetuned_mix:
    kind: finetune
    inputs: {start: "${finetuned}"}
    config: {terrains: *mix}
  finetuned_alone:
    kind: finetune
    inputs: {start: "${finetuned}"}
    config: {terrains: {climb_down_stones: 1.0}}

  evaluate:
    kind: evaluate
    inputs: {policies: ["${distilled}", "${finetuned}", "${scratch_alone}", "${distilled_mix}", "${distilled_alone}",
                        "${finetuned_mix}", "${finetuned_alone}"]}

  # the fine-tuned student's two arms again, seed 1: does the mix's lead hold?
  finetuned_mix_seed1:
    kind: finetune
    inputs: {start: "${finetuned}"}
    config: {terrains: *mix, seed: 1}
  finetuned_alone_seed1:
    kind: finetune
    inputs: {start: "${finetuned}"}
    config: {terrains: {climb_down_stones: 1.0}, seed: 1}
  evaluate_seed1:
    kind: evaluate
    inputs: {policies: ["${finetuned_mix_seed1}", "${finetuned_alone_seed1}"]}

report:
  compare:
    methods:
      from scratch: {new terrain alone: scratch_alone}
      from the distilled student: {3 % in the old mix: distilled_mix, new terrain alone: distilled_alone}
      from the fine-tuned student: {3 % in the old mix: finetuned_mix, new terrain alone: finetuned_alone}
    terrain_sets:
      new terrain: [climb_down_stones]
      old terrains: [walk, climb, jump, parkour_line]
      unseen: [tables]  # in no mix: a table column, no curve
