terrains: {walk: 1.0}
num_envs: 256
iterations: 100000
env:
  num_rows: 10
  nthread: 1
  joint_velocity_termination: false
  termination_tilt_deg: 70.0
  rewards:
    only_positive: true
    weights: {move_to_target: 10.0, termination: 0.0}
ppo:
  init_std: 0.25
  entropy_coef: 0.002
  schedule: fixed
  learning_rate: 5.0e-4
  num_learning_epochs: 4
  actor_hidden_dims: [256, 128, 64]
  critic_hidden_dims: [256, 128, 64]
