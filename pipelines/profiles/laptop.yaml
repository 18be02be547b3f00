# The robot the committed checkpoints were trained on (checkpoints/): stiffer joint PD than legged_gym's 80 / 2,
# no termination on the joint-velocity limit (it stays a penalty) and a 70 deg fall limit. Every stage kind trains or
# evaluates with the same gains: a stage refuses a policy trained on other gains.
# Include it from a pipeline with `include: profiles/laptop.yaml`; the pipeline's own defaults go on top.
defaults:
  expert:
    env: &robot {pd_stiffness: 150.0, pd_damping: 4.0, joint_velocity_termination: false, termination_tilt_deg: 70.0}
  distill:
    env: *robot
  finetune:
    env: *robot
  evaluate:
    env: *robot
  hierarchical:
    env: *robot
  vae:
    env: *robot
  record:
    env: *robot
