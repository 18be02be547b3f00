# The laptop walk expert from scratch: what checkpoints/lt_expert_walk holds (experiments/laptop/pipeline.yaml starts from it).
#   expert_walk            600 PPO iterations, 256 envs (~20 min on 2 idle cores): the issue's 20-minute budget
#   expert_walk_continued  500 more, from it (~20 min): the committed walk expert
#   evaluate_walk          success at difficulty 0.9 over 1000 roll-outs (issue 5, item 1)
# The expert block below is laptop.yaml's, except the iterations and `unclipped` (found after this run; its
# comments say why each value).
name: laptop_walk
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  expert:
    num_envs: 256
    iterations: 600  # ~20 min on 2 idle cores (experiments/results-history.md)
    checkpoint_every: 25
    eval_episodes: 0  # success at difficulty 0.9 comes from the evaluate stages
    env:
      num_rows: 10
      rewards:
        only_positive: true
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
    ppo:
      init_std: 0.5
      desired_kl: 0.04  # rsl_rl's 0.01 suits std ~1; KL grows as 1/std^2
      entropy_coef: 0.001  # at 0.005 the std doubled (0.46 -> 0.92) over iterations 300-500 and the reward fell
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]

stages:
  expert_walk: {kind: expert, config: {terrains: {walk: 1.0}}}
  expert_walk_continued:
    kind: expert
    config: {terrains: {walk: 1.0}, iterations: 500}
    inputs: {init_from: "${expert_walk}"}
  evaluate_walk:
    kind: evaluate
    inputs: {policies: ["${expert_walk}", "${expert_walk_continued}"]}
    config: {terrains: [walk], difficulty: 0.9, episodes: 1000, num_envs: 250}
