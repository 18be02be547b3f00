# Learning A/B of a cheaper PPO update (issue 21): today's update (fp32, every mini-batch doubled by its mirror image)
# against bf16 autocast + `symmetry_fraction: 0.5` (half of each mini-batch and its mirror: the update costs what it
# costs without symmetry), two seeds each, the walk expert from scratch at 128 envs for 100 iterations. Each pair
# runs side by side (one core each, physics included: env.nthread 1), so their wall times see the same load.
# Rerun: PARKOUR_HOME=/tmp/tp parkour pipeline run experiments/throughput/pipeline.yaml
name: throughput_ab
name_prefix: tp_
executor: {kind: local, max_workers: 2, threads: 2}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  expert:
    terrains: {walk: 1.0}
    num_envs: 128
    iterations: 100
    checkpoint_every: 20
    eval_episodes: 0
    env:
      nthread: 1
      num_rows: 10
      rewards:
        only_positive: true
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
    ppo:  # laptop_walk's
      init_std: 0.5
      desired_kl: 0.04
      entropy_coef: 0.001
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]
      mixed_precision: false
  evaluate:
    terrains: [walk]
    difficulty: 0.3
    episodes: 64
    num_envs: 64

stages:
  today_s0: {kind: expert, config: {seed: 0}}
  fast_s0: {kind: expert, config: {seed: 0, ppo: {mixed_precision: true, symmetry_fraction: 0.5}}}
  today_s1: {kind: expert, config: {seed: 1}}
  fast_s1: {kind: expert, config: {seed: 1, ppo: {mixed_precision: true, symmetry_fraction: 0.5}}}
  evaluate_ab:
    kind: evaluate
    inputs: {policies: ["${today_s0}", "${fast_s0}", "${today_s1}", "${fast_s1}"]}
