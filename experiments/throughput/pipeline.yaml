# Learning A/B of a cheaper PPO update (issue 21): today's update (fp32, every mini-batch doubled by its mirror image)
# against bf16 autocast + `symmetry_fraction: 0.5` (half of each mini-batch and its mirror: the update costs what it
# costs without symmetry), on 128 envs at one core each (physics included: env.nthread 1), side by side so that
# their wall times see the same load:
#   today_s0 / fast_s0     the walk expert from scratch, 100 iterations (no curriculum row reached by either arm)
#   cont_{today,fast}_s{0,1}  the committed walk expert continued for 60 iterations (init_from resets its curriculum
#                          to the first row: how fast it climbs back is the signal), two seeds, all four at once
# "today" is the update before `symmetry_fraction` (1.0, set explicitly: 0.5 was the default when these ran).
# Table: python experiments/throughput/ab_table.py STORE ... STAGE ...
# Rerun: PARKOUR_HOME=/tmp/tp parkour pipeline run experiments/throughput/pipeline.yaml
name: throughput_ab
name_prefix: tp_
executor: {kind: local, max_workers: 4, threads: 4}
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
  today_s0: {kind: expert, config: {seed: 0, ppo: {symmetry_fraction: 1.0}}}
  fast_s0: {kind: expert, config: {seed: 0, ppo: {mixed_precision: true, symmetry_fraction: 0.5}}}
  walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk}}
  cont_today_s0: &cont
    kind: expert
    config: {seed: 0, iterations: 60, ppo: {symmetry_fraction: 1.0}}
    inputs: {init_from: "${walk}"}
  cont_fast_s0: &cont_fast
    kind: expert
    config: {seed: 0, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 0.5}}
    inputs: {init_from: "${walk}"}
  cont_today_s1: {<<: *cont, config: {seed: 1, iterations: 60, ppo: {symmetry_fraction: 1.0}}}
  cont_fast_s1: {<<: *cont_fast, config: {seed: 1, iterations: 60,
                                        ppo: {mixed_precision: true, symmetry_fraction: 0.5}}}
  # two learning epochs instead of four, the rest as cont_fast: the update at about half its cost, against
  # cont_fast_s0/s1 run at the same time (the four side by side: PARKOUR_HOME=/tmp/tp2 ... --stage cont_fast_s0,...)
  cont_e2_s0: {<<: *cont_fast, config: {seed: 0, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 0.5,
                                                                        num_learning_epochs: 2}}}
  cont_e2_s1: {<<: *cont_fast, config: {seed: 1, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 0.5,
                                                                        num_learning_epochs: 2}}}
  # four more seeds of each continued arm, the three arms of a seed side by side:
  #   PARKOUR_HOME=/tmp/tp4 parkour pipeline run experiments/throughput/pipeline.yaml --stage cont_today_s2,...
  cont_today_s2: {<<: *cont, config: {seed: 2, iterations: 60, ppo: {symmetry_fraction: 1.0}}}
  cont_today_s3: {<<: *cont, config: {seed: 3, iterations: 60, ppo: {symmetry_fraction: 1.0}}}
  cont_today_s4: {<<: *cont, config: {seed: 4, iterations: 60, ppo: {symmetry_fraction: 1.0}}}
  cont_today_s5: {<<: *cont, config: {seed: 5, iterations: 60, ppo: {symmetry_fraction: 1.0}}}
  cont_fast_s2: {<<: *cont_fast, config: {seed: 2, iterations: 60,
                                          ppo: {mixed_precision: true, symmetry_fraction: 0.5}}}
  cont_fast_s3: {<<: *cont_fast, config: {seed: 3, iterations: 60,
                                          ppo: {mixed_precision: true, symmetry_fraction: 0.5}}}
  cont_fast_s4: {<<: *cont_fast, config: {seed: 4, iterations: 60,
                                          ppo: {mixed_precision: true, symmetry_fraction: 0.5}}}
  cont_fast_s5: {<<: *cont_fast, config: {seed: 5, iterations: 60,
                                          ppo: {mixed_precision: true, symmetry_fraction: 0.5}}}
  cont_e2_s2: {<<: *cont_fast, config: {seed: 2, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 0.5,
                                                                        num_learning_epochs: 2}}}
  cont_e2_s3: {<<: *cont_fast, config: {seed: 3, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 0.5,
                                                                        num_learning_epochs: 2}}}
  cont_e2_s4: {<<: *cont_fast, config: {seed: 4, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 0.5,
                                                                        num_learning_epochs: 2}}}
  cont_e2_s5: {<<: *cont_fast, config: {seed: 5, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 0.5,
                                                                        num_learning_epochs: 2}}}
  # the two changes of cont_fast apart: bf16 with every mini-batch doubled by its mirror (the default since the
  # four-seed A/B above)
  cont_bf16_s0: {<<: *cont, config: {seed: 0, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 1.0}}}
  cont_bf16_s1: {<<: *cont, config: {seed: 1, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 1.0}}}
  cont_bf16_s2: {<<: *cont, config: {seed: 2, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 1.0}}}
  cont_bf16_s3: {<<: *cont, config: {seed: 3, iterations: 60, ppo: {mixed_precision: true, symmetry_fraction: 1.0}}}
  # and fp32 with half of each mini-batch mirrored
  cont_half_s0: {<<: *cont, config: {seed: 0, iterations: 60, ppo: {mixed_precision: false, symmetry_fraction: 0.5}}}
  cont_half_s1: {<<: *cont, config: {seed: 1, iterations: 60, ppo: {mixed_precision: false, symmetry_fraction: 0.5}}}
  cont_half_s2: {<<: *cont, config: {seed: 2, iterations: 60, ppo: {mixed_precision: false, symmetry_fraction: 0.5}}}
  cont_half_s3: {<<: *cont, config: {seed: 3, iterations: 60, ppo: {mixed_precision: false, symmetry_fraction: 0.5}}}
