terrains: {walk: 1.0}
num_envs: 256
iterations: 100000
env:
  num_rows: 10
  nthread: 1
  pd_stiffness: 150.0
  pd_damping: 4.0
  joint_velocity_termination: false
  rewards:
    only_positive: true
    weights: {move_to_target: 10.0, termination: -200.0}
ppo:
  init_std: 0.5
  num_learning_epochs: 4
  actor_hidden_dims: [256, 128, 64]
  critic_hidden_dims: [256, 128, 64]
