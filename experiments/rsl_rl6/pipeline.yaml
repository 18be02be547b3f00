# rsl-rl-lib 6.1 against 5.5: the same short trainings and evaluation under each, from one seed each. Run it in a
# checkout of each version, with separate stores (the code hash differs, so nothing is shared anyway):
#   PARKOUR_HOME=/tmp/rr6 parkour pipeline run experiments/rsl_rl6/pipeline.yaml
# The old checkout: `git worktree add /tmp/old b93acdb` (the commit before the move), this file copied into it,
# `pip install --no-deps --target /tmp/rsl55/site rsl-rl-lib==5.5.2`, then from /tmp/old:
#   PYTHONPATH=/tmp/old:/tmp/rsl55/site PARKOUR_HOME=/tmp/rr55 python -m orchestrator.cli pipeline run \
#     experiments/rsl_rl6/pipeline.yaml
#   scratch_s0          the walk expert from scratch, 30 iterations (its weights' initialisation and first updates)
#   cont_s0, cont_s1    the committed walk expert continued for 40 iterations, two seeds
#   distill             a depth student from three experts, 8 DAgger iterations (CNN + LSTM, truncated BPTT)
#   finetune            it, fine-tuned: 3 critic warm-up iterations with the actor frozen, then 5 of PPO
#   evaluate            all of them and the committed walk expert, on walk at difficulty 0.5
name: rsl_rl6
name_prefix: rr_
executor: {kind: local, max_workers: 2, threads: 2}  # each stage at one thread (below): the same
# floating-point sums in both runs, whatever ran beside it
include: ../../pipelines/profiles/laptop.yaml

defaults:
  expert:
    terrains: {walk: 1.0}
    num_envs: 128
    iterations: 40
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

stages:
  walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  stones: {kind: import, config: {path: ../../checkpoints/lt_expert_stones3}}
  scratch_s0: {kind: expert, threads: 1, config: {seed: 0, iterations: 30}}
  cont_s0: {kind: expert, threads: 1, config: {seed: 0}, inputs: {init_from: "${walk}"}}
  cont_s1: {kind: expert, threads: 1, config: {seed: 1}, inputs: {init_from: "${walk}"}}
  distill:
    kind: distill
    threads: 1
    config: {iterations: 8, num_envs: 32, terrains: {walk: 1.0, climb: 1.0, stepping_stones: 1.0}}
    inputs: {experts: ["${walk}", "${climb}", "${stones}"]}
  finetune:
    kind: finetune
    threads: 1
    config: {iterations: 5, critic_warmup_iterations: 3, num_envs: 32, terrains: {walk: 1.0, climb: 1.0}}
    inputs: {start: "${distill}"}
  evaluate:
    kind: evaluate
    threads: 1
    inputs: {policies: ["${walk}", "${scratch_s0}", "${cont_s0}", "${cont_s1}", "${distill}", "${finetune}"]}
    config: {terrains: [walk], difficulty: 0.5, episodes: 64, num_envs: 64}
