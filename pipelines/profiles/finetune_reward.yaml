# The reward the committed students are fine-tuned with: the experts' own shaping on top of Table 2. Under Table 2's
# reward alone (no velocity shaping, full penalties from the first step) a short fine-tuning loses more of the
# student's walking than under this one. Legged_gym's positive clip keeps an early step's penalties from teaching the
# robot to end its episode; the termination, standing-still and target-pose penalties stay after the clip (inside
# it a robot standing short of the target pays nothing); the velocity kernel towards the target stays on all along
# (it fades only at 100 % success); the motion penalties start at a tenth of their weight.
# Include it with `include: [profiles/laptop.yaml, profiles/finetune_reward.yaml]`.
defaults:
  finetune:
    env: &rl_reward
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
  hierarchical:  # the baselines' RL phase, fine-tuned the same way
    env: *rl_reward
  vae:
    env: *rl_reward
