# Session 8 of issue 5: why fine-tuning lowers the student's own reward. In every fine-tuning since session 6 the
# KL-adaptive schedule took the learning rate to rsl_rl's 1e-5 floor in the first PPO iteration (the CNN + LSTM
# student at sigma 0.15 moves more than twice the KL target at any larger step), and rsl_rl steps actor and critic
# with one optimizer: the fresh critic learnt at 1e-3 during its warm-up, then at 1e-5 (its value loss rose 0.05-0.09
# -> 0.3-0.45 when PPO began, session 7's mix). Both arms fine-tune lt_distill6_det on its three experts' terrains
# plus the parkour line; in one the critic keeps its own Adam at 1e-3 (`critic_learning_rate`).
# Results in experiments/results-history.md ("Session 8").
name: laptop_s8
name_prefix: lt_
executor: local
include:  # the committed checkpoints' robot: joint PD 150 / 4, terminations; the students' fine-tuning reward
  - ../../pipelines/profiles/laptop.yaml
  - ../../pipelines/profiles/finetune_reward.yaml

defaults:
  distill:  # session 7's continuation of lt_distill6 (distill6_det): 128 envs, sigma 0.2, half the envs noise-free
    num_envs: 128
    action_noise_std: 0.2
    deterministic_fraction: 0.5
    checkpoint_every: 25
    iterations: 150
    terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
    env:
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3]}
  finetune:  # session 7's recipe: the experts' reward, KL-adaptive steps from 1e-4, sigma 0.15
    num_envs: 128
    critic_warmup_iterations: 15
    iterations: 120
    learning_rate: 1.0e-4
    init_std: 0.15
    ppo: {schedule: adaptive, desired_kl: 0.01}
    terrains: {walk: 0.3, climb: 0.25, jump: 0.25, parkour_line: 0.2}
    env:
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3], climb_down_stones: [0.0, 0.3]}
      initial_max_row: 4
  evaluate:
    difficulty: 0.3
    terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15}
    episodes: 64
    num_envs: 64
    max_envs: 64

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  jump6_start: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  distill6_det_start: {kind: import, config: {path: ../../checkpoints/lt_distill6_det}}

  finetune_shared:  # the control: one optimizer, the critic's steps follow the actor's schedule
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
  finetune_critic:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {critic_learning_rate: 1.0e-3}
  # both arms lost their training success the same way (0.4 -> 0.0 over PPO iterations 45-120, rows 1.5 -> 0.6):
  # not the critic. Is it the actor's updates at all? The same run with the actor frozen throughout (warm-up only)
  finetune_frozen:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {critic_warmup_iterations: 135, iterations: 0}
  # Both collapsed policies time out 2.9 m short with a good heading: PPO slowed them down. Their torque-limit penalty
  # is ~2x the experts' at the same scale (-0.1 to -0.23 per step at 0.1-0.37 of its weight, against the velocity
  # reward's 0.02-0.03); under only_positive the step's total then clips to 0, and walking slower earns more than
  # walking fast. The same fine-tuning without the motion penalties (scale 0, kept there: no fade), the task terms,
  # the velocity shaping and the unclipped don't-wait / stand-at-target as before
  finetune_task_only:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config:
      env: &task_only
        pd_stiffness: 150.0
        pd_damping: 4.0
        joint_velocity_termination: false
        termination_tilt_deg: 70.0
        num_rows: 10
        difficulty_ranges:
          {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3], climb_down_stones: [0.0, 0.3]}
        initial_max_row: 4
        rewards:
          only_positive: true
          unclipped: [termination, dont_wait, stand_at_target]
          exploration_fade_success: null
          penalty_start_scale: 0.0
          weights: {velocity_to_target: 3.0, termination: 0.0}
  evaluate_reward:
    kind: evaluate
    inputs: {policies: ["${finetune_task_only}"]}  # the others: evaluate_critic
    config: {terrains: [walk, climb, jump, parkour_line, tables]}
  evaluate_critic:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_shared}", "${finetune_critic}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables]}

  # The student does not jump (0-3 % with its mean, session 7), with the depth noise off too (0 %, 64 roll-outs,
  # scripts/episode_ends.py with DepthNoiseConfig's noise steps off). No camera sees the ground under the belly: the
  # hind legs must take off on an edge the front cameras saw ~0.75 s (~37 steps) earlier. DAgger's truncated BPTT
  # (gradient_length 8 = 0.16 s) gives the LSTM no gradient across that span. The same continuation as session 7's
  # distill6_det2 (jump 3.1 % after 300 iterations at gradient_length 8), with BPTT over 24 and over 48 steps:
  distill_bptt24:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"], start: "${distill6_det_start}"}
    config: {distill: {learning_rate: 5.0e-4, gradient_length: 24}}
  distill_bptt48:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"], start: "${distill6_det_start}"}
    config: {distill: {learning_rate: 5.0e-4, num_steps_per_env: 48, gradient_length: 48}}
  evaluate_bptt:
    kind: evaluate
    inputs: {policies: ["${jump6_start}", "${distill6_det_start}", "${distill_bptt24}", "${distill_bptt48}"]}
    config: {terrains: [jump, climb, walk, tables, parkour_line]}

  # It collapsed the same way (0.44 -> 0.00): neither the critic nor the reward. With the actor frozen it held, so the
  # actor's updates do it, at one rate whatever they optimize: diffusion. 768-sample mini-batches make PPO's gradient
  # mostly noise, and Adam takes a full lr-sized step on every weight whatever the gradient's size: ~1e-5 x sqrt(900
  # steps) x momentum ~ 1-2e-3 per weight when the collapse began. A pull back towards the start weights after each
  # step (anchor_pull) bounds that random walk (~lr / sqrt(2 x pull)) but lets a consistent gradient go lr / pull
  finetune_anchor2:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {anchor_pull: 0.002}
  finetune_anchor5:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {anchor_pull: 0.005}
  evaluate_anchor:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_shared}", "${finetune_anchor2}", "${finetune_anchor5}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables]}

  # Repeated fine-tuning on climb down on stones with the task-only reward, from the task-only fine-tuned student
  # (the paper starts it from the fine-tuned policy), with the old terrains in the mix and on the new terrain alone
  finetune_stones_mix:
    kind: finetune
    inputs: {start: "${finetune_task_only}"}
    config:
      terrains: {walk: 0.2, climb: 0.2, jump: 0.1, parkour_line: 0.1, climb_down_stones: 0.4}
      env: *task_only
  finetune_stones_alone:
    kind: finetune
    inputs: {start: "${finetune_task_only}"}
    config:
      terrains: {climb_down_stones: 1.0}
      env: *task_only
  evaluate_stones:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_task_only}", "${finetune_stones_mix}",
                        "${finetune_stones_alone}"]}
    config: {terrains: [climb_down_stones, walk, climb, jump, parkour_line, tables],
             terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15, climb_down_stones: 0.1}}

  # The anchors did not stop it (both collapsed, pull 0.002 some 15 iterations later): the direction is systematic,
  # not a random walk. Is it the student (recurrent CNN actor, fresh critic) or the recipe? The walk expert (MLP,
  # its own trained critic) under the same PPO settings on walk, beside the student on walk alone
  expert_walk_recipe:
    kind: expert
    inputs: {init_from: "${walk_start}"}
    config:
      terrains: {walk: 1.0}
      num_envs: 128
      iterations: 135
      init_from_std: 0.15
      checkpoint_every: 25
      eval_episodes: 0
      env: *task_only
      ppo: {learning_rate: 1.0e-4, schedule: adaptive, desired_kl: 0.01, entropy_coef: 0.001, symmetry: false,
            init_std: 0.15, actor_hidden_dims: [256, 128, 64], critic_hidden_dims: [256, 128, 64]}
  # ran as walk 1.0 + the defaults' mix (the loader merged terrain mixes until session 9); now walk alone
  finetune_walk_only:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {terrains: {walk: 1.0}, env: *task_only}
  evaluate_recipe:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${expert_walk_recipe}", "${finetune_walk_only}"]}
    config: {terrains: [walk]}

  # The recipe improved the walk expert (62.5 -> 76.6 % on walk) and held the student on walk alone (51.6 -> 54.7 %,
  # rows 1.5 -> 2.55): the collapse is the student's on the mix. The student fails jump (~2 %): is it the jump tiles?
  # The task-only mix without jump
  # ran with the defaults' jump 0.25 merged in (see finetune_walk_only); now without jump
  finetune_mix_nojump:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {terrains: {walk: 0.4, climb: 0.35, parkour_line: 0.25}, env: *task_only}
  evaluate_nojump:
    kind: evaluate
    inputs: {policies: ["${finetune_mix_nojump}"]}  # the start and the other fine-tunings: evaluate_critic / _anchor
    config: {terrains: [walk, climb, jump, parkour_line, tables]}

  # Fewer, larger PPO steps: finetune_task_only's mix and reward with one mini-batch of all 3072 samples and two
  # epochs (2 optimizer steps an iteration instead of 16)
  finetune_big_steps:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config:
      env: *task_only
      ppo: {schedule: adaptive, desired_kl: 0.01, num_mini_batches: 1, num_learning_epochs: 2}
  evaluate_big_steps:
    kind: evaluate
    inputs: {policies: ["${finetune_big_steps}"]}  # the start and the other fine-tunings: evaluate_critic / _anchor
    config: {terrains: [walk, climb, jump, parkour_line, tables]}
