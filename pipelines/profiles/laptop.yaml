# The robot the committed checkpoints were trained on: ANYmal D with joint PD 150 / 4, no termination on the
# joint-velocity limit and a 70 deg fall limit (sim/robots.yaml). Every stage that simulates runs it, and a stage
# refuses a policy trained on another robot variant.
# Include it from a pipeline with `include: profiles/laptop.yaml`; the pipeline's own settings go on top.
robot: anymal_d_laptop
