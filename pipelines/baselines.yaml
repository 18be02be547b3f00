# The paper's comparison of three skill-combination methods (its figure "Comparison of three skill combination
# methods"), at laptop scale: distillation + fine-tuning, the hierarchical expert selector (Hoeller et al. 2023) and
# the VAE latent-skill policy, each pre-trained in the distillation setup and from scratch, on the same committed
# experts and the same budget. Pre-trained arms: 40 DAgger iterations towards the terrain's expert (its actions, its
# one-hot, the latent of its action), then 5 critic warm-up + 35 PPO iterations. From-scratch arms: 40 PPO
# iterations. The VAE arms also train their VAE first (40 rounds on the experts' roll-outs), as in the paper.
# Then every policy is evaluated on the expert terrains (walk, climb, jump), the fine-tuning ones (parkour line,
# gap-climb: the skill blend of climbing and jumping) and one no policy was trained on (climb down on stones), at
# 50 % and at 100 % of each terrain's training difficulty. `parkour report pipelines/baselines.yaml --out DIR` draws
# the paper-layout figure (`report.compare` below: mean training success over iterations, min-max over the terrain
# types of a set) and each evaluation's mean success per method and terrain set.
name: baselines
name_prefix: bl_
executor: {kind: local, max_workers: 1}
include:  # the committed experts' robot settings (joint PD, terminations) for every stage; the RL phase's reward
  - profiles/laptop.yaml
  - profiles/finetune_reward.yaml

defaults:
  distill:
    env: &env
      num_rows: 5
      difficulty_ranges: &ranges {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3],
                                  gap_climb: [0.0, 0.3], climb_down_stones: [0.0, 0.3]}
  finetune:
    env: &rl_env
      <<: *env
      initial_max_row: 2  # as demo.yaml: start on the easier rows, not only row 0
  hierarchical: &high
    env: *rl_env
    num_envs: 64
    terrains: &mix {walk: 0.25, climb: 0.2, jump: 0.2, parkour_line: 0.2, gap_climb: 0.15}
    pretrain_terrains: &expert_mix {walk: 1.0, climb: 1.0, jump: 1.0}
    pretrain_iterations: 40
    deterministic_fraction: 0.5
    iterations: 40
  vae:
    <<: *high
    vae: {iterations: 40}
  evaluate:
    episodes: 20
    num_envs: 20
    terrains: [walk, climb, jump, parkour_line, gap_climb, climb_down_stones]

stages:
  expert_walk: {kind: import, config: {path: ../checkpoints/lt_expert_walk_tuned}}
  expert_climb: {kind: import, config: {path: ../checkpoints/lt_expert_climb}}
  expert_jump: {kind: import, config: {path: ../checkpoints/lt_expert_jump6}}

  # --- distillation + fine-tuning (the paper's method) ---------------------------------------------------------------
  distill:
    kind: distill
    inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_jump}"]}
    config: {terrains: *expert_mix, num_envs: 64, iterations: 40, deterministic_fraction: 0.5}
  finetune:
    kind: finetune
    inputs: {start: "${distill}"}
    config:
      terrains: *mix
      num_envs: 64
      critic_warmup_iterations: 5
      iterations: 35
      learning_rate: 1.0e-4
      init_std: 0.1
      ppo: {schedule: adaptive, desired_kl: 0.01}
  # "without pre-training is standard RL": the same student, untrained (one DAgger iteration at a vanishing
  # learning rate only sets its input normaliser), then PPO at the experts' rate and std
  rl_init:
    kind: distill
    inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_jump}"]}
    config: {terrains: *expert_mix, num_envs: 64, iterations: 1, distill: {learning_rate: 1.0e-12}}
  rl_scratch:
    kind: finetune
    inputs: {start: "${rl_init}"}
    config:
      terrains: *mix
      num_envs: 64
      critic_warmup_iterations: 0
      iterations: 40
      learning_rate: 1.0e-3
      init_std: 1.0
      ppo: {schedule: adaptive, desired_kl: 0.01}

  # --- hierarchical: pick an expert and shift its command every step ------------------------------------------------
  hier_pre:
    kind: hierarchical
    inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_jump}"]}
    config:
      pretrain: true
      critic_warmup_iterations: 5
      iterations: 35
      ppo: {learning_rate: 1.0e-4, init_std: 0.1, desired_kl: 0.01}
  hier_scratch:
    kind: hierarchical
    inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_jump}"]}
    config: {pretrain: false, ppo: {learning_rate: 1.0e-3, init_std: 0.3}}

  # --- VAE: a policy in the latent space of the experts' motions ----------------------------------------------------
  vae_pre:
    kind: vae
    inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_jump}"]}
    config:
      pretrain: true
      critic_warmup_iterations: 5
      iterations: 35
      ppo: {learning_rate: 1.0e-4, init_std: 0.1, desired_kl: 0.01}
  vae_scratch:
    kind: vae
    inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_jump}"]}
    config: {pretrain: false, ppo: {learning_rate: 1.0e-3, init_std: 0.5}}

  # --- one evaluation, at 50 % and at 100 % of each terrain's training difficulty ----------------------------------
  evaluate_50:
    kind: evaluate
    inputs: &policies
      policies: ["${expert_walk}", "${expert_climb}", "${expert_jump}", "${finetune}", "${rl_scratch}",
                 "${hier_pre}", "${hier_scratch}", "${vae_pre}", "${vae_scratch}"]
    config:
      difficulty: 0.5
      terrain_difficulty: {climb: 0.15, jump: 0.1, parkour_line: 0.15, gap_climb: 0.15, climb_down_stones: 0.15}
  evaluate_100:
    kind: evaluate
    inputs: *policies
    config:
      difficulty: 1.0
      terrain_difficulty: {climb: 0.3, jump: 0.2, parkour_line: 0.3, gap_climb: 0.3, climb_down_stones: 0.3}

report:
  compare:
    methods:
      distill + fine-tune: {pre-trained: finetune, from scratch: rl_scratch}
      hierarchical: {pre-trained: hier_pre, from scratch: hier_scratch}
      VAE: {pre-trained: vae_pre, from scratch: vae_scratch}
    terrain_sets:
      expert terrains: [walk, climb, jump]
      new terrains: [parkour_line]
      gap-climb: [gap_climb]
      unseen: [climb_down_stones]  # in no training mix: a table column, no curve
