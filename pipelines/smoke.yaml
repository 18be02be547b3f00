# The smallest run of the real stages, for tests: three experts (low wall from climb, as in full.yaml), distill,
# fine-tune with parkour line added, evaluate. Seconds per stage; nothing here learns.
name: smoke
name_prefix: smoke_
executor: local

defaults:
  expert: {num_envs: 8, iterations: 2, checkpoint_every: 1, eval_episodes: 2}

stages:
  expert_walk: {kind: expert, config: {terrains: {walk: 1.0}}}
  expert_climb: {kind: expert, config: {terrains: {climb: 1.0}}}
  expert_low_wall:
    kind: expert
    config: {terrains: {low_wall: 1.0}}
    inputs: {init_from: "${expert_climb}"}

  distill:
    kind: distill
    inputs: {experts: ["${expert_walk}", "${expert_climb}", "${expert_low_wall}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, low_wall: 1.0}
      num_envs: 8
      iterations: 2
      action_noise_std: 0.2

  finetune:
    kind: finetune
    inputs: {start: "${distill}"}
    config:
      terrains: {walk: 0.3, climb: 0.3, low_wall: 0.2, parkour_line: 0.2}
      num_envs: 8
      critic_warmup_iterations: 1
      iterations: 2
      learning_rate: 1.0e-4
      init_std: 0.3

  evaluate:
    kind: evaluate
    inputs: {policies: ["${expert_walk}", "${distill}", "${finetune}"]}
    config:
      terrains: [walk, climb, low_wall, parkour_line]
      difficulty: 0.5
      episodes: 2
