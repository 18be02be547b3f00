# Robot variants a pipeline names (`robot: <name>`): ANYmal D (sim/robot.py) with the env fields each fixes
# (sim/variants.py, RobotVariant). A stage on a variant takes its values, a policy records the variant it was trained
# on, and a stage refuses a policy of another. Add one with a name, a summary and the EnvConfig fields it fixes;
# `anymal_d`, the base, fixes nothing.
anymal_d_laptop:
  summary: >-
    The robot of the committed checkpoints (laptop-scale training): joint PD 150 / 4 instead of legged_gym's 80 / 2,
    which keeps an untrained, flailing policy on its feet far more often (5x fewer falls under random actions), so a
    small sample budget still learns; the joint-velocity limit stays a penalty, not a termination; falls end at 70 deg
    of tilt.
  fixes: {pd_stiffness: 150.0, pd_damping: 4.0, joint_velocity_termination: false, termination_tilt_deg: 70.0}
