# `parkour stage run expert --config docs/probes/tables_scan.yaml` in a store holding lt_walk_start@v1 (the import
# of checkpoints/lt_expert_walk_tuned): laptop_continue.yaml's expert_tables_scan, run beside that pipeline at one
# thread. The tables expert whose actor also reads the lidar-like scan (session 3's tables expert, on the elevation
# map alone, read each table top as a 0.93 m wall and never succeeded); the scan's input weights start at zero.
name: lt_expert_tables_scan
threads: 1
inputs: {init_from: lt_walk_start@v1}
config:
  terrains: {tables: 1.0}
  actor_obs: [proprio, command, elevation_fine, scan]
  num_envs: 256
  iterations: 350
  checkpoint_every: 25
  eval_episodes: 0
  init_from_std: 0.2
  ppo: {init_std: 0.5, desired_kl: 0.04, entropy_coef: 0.001, num_learning_epochs: 4,
        actor_hidden_dims: [256, 128, 64], critic_hidden_dims: [256, 128, 64]}
  env:
    num_rows: 10
    pd_stiffness: 150.0
    pd_damping: 4.0
    joint_velocity_termination: false
    termination_tilt_deg: 70.0
    difficulty_ranges: {tables: [0.0, 0.5]}
    rewards:
      only_positive: true
      unclipped: [termination, dont_wait, stand_at_target]
      exploration_fade_success: 1.0
      penalty_start_scale: 0.1
      weights: {velocity_to_target: 3.0, termination: 0.0}
