# Session 5 of issue 5: the third obstacle expert (stepping stones) and one more jump continuation, on documented
# laptop-scale ranges, from the committed experts (checkpoints/). Same robot, terminations and reward shaping as
# laptop_continue.yaml, whose defaults this file repeats (a pipeline file stands alone).
#   - stepping stones: the walk expert does not move on them at all (0 % at difficulty 0, 0.8 m stones with 5 cm
#     gaps: it times out 4.7 m from the target, docs/results.md); started from walk at std 0.2, as laptop.yaml
#     starts its obstacle experts; range 0-0.3 = stones 0.80-0.65 m, gaps 0.05-0.14 m, height jitter up to 3 cm
#   - jump: jump5 (69 / 75 / 47 % at 0 / 0.1 / 0.2) continued on gaps up to difficulty 0.2 (0.10-0.28 m)
name: laptop_experts
name_prefix: lt_
executor: local

defaults:
  expert:
    num_envs: 256
    iterations: 300
    init_from_std: 0.15
    checkpoint_every: 25
    eval_episodes: 0
    env:
      num_rows: 10
      pd_stiffness: 150.0
      pd_damping: 4.0
      joint_velocity_termination: false
      termination_tilt_deg: 70.0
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
  evaluate:
    env: {pd_stiffness: 150.0, pd_damping: 4.0, joint_velocity_termination: false, termination_tilt_deg: 70.0}

stages:
  walk_start: {kind: import, config: {path: ../checkpoints/lt_expert_walk_tuned}}
  jump5_start: {kind: import, config: {path: ../checkpoints/lt_expert_jump5}}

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
  # the same seed; compare the curves and the evaluation (docs/results.md)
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
