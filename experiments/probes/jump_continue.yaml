seed: 0
terrains:
  jump: 1.0
num_envs: 256
iterations: 250
checkpoint_every: 25
ppo:
  num_steps_per_env: 24
  learning_rate: 0.001
  schedule: adaptive
  desired_kl: 0.04
  num_learning_epochs: 4
  num_mini_batches: 4
  clip_param: 0.2
  gamma: 0.99
  lam: 0.95
  value_loss_coef: 1.0
  entropy_coef: 0.001
  max_grad_norm: 1.0
  init_std: 0.5
  actor_hidden_dims:
  - 256
  - 128
  - 64
  critic_hidden_dims:
  - 256
  - 128
  - 64
  symmetry: true
  symmetry_augmentation: true
  mirror_loss_coeff: 0.0
env:
  num_rows: 10
  pd_stiffness: 150.0
  pd_damping: 4.0
  joint_velocity_termination: false
  termination_tilt_deg: 70.0
  rewards:
    only_positive: true
    unclipped:
    - termination
    - dont_wait
    - stand_at_target
    exploration_fade_success: 1.0
    penalty_start_scale: 0.1
    weights:
      velocity_to_target: 3.0
      termination: 0.0
  difficulty_ranges:
    jump:
    - 0.0
    - 0.3
eval_episodes: 0
init_from_std: null
