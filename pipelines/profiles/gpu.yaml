# Physics on one CUDA GPU: MuJoCo Warp (`pip install -e '.[gpu]'`), with the policy, rollout storage and updates on
# the same device (stages.training.policy_device); depth and scan rays on Warp's BVH there. Every stage kind that
# simulates gets it. `device: auto` instead takes the GPU when one is there and falls back to batch on the CPU.
defaults:
  expert:
    env: &gpu {backend: warp, device: cuda}
  distill:
    env: *gpu
  finetune:
    env: *gpu
  evaluate:  # one roll-out per env: each policy's 1000 in one slice, the 9 experts in one simulation
    num_envs: 1000
    max_envs: 9000
    env: *gpu
  hierarchical:
    env: *gpu
  vae:
    env: *gpu
  record:
    env: *gpu
