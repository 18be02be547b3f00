# Session 9 of issue 5: where in the student the fine-tuning collapse lives. Every session-8 fine-tuning of
# lt_distill6_det on the mix collapsed. Swapping the collapsed policy's weights into the start one part at a time
# (experiments/scripts/swap_weights.py, 64 roll-outs): the depth encoder's share of the update alone raised walk 50 -> 66 %,
# climb 45 -> 73 %, the parkour line 41 -> 48 %; the memory's share alone (walk 6 %) or the head's (3 %) broke it.
# So: fine-tune with the memory and the head frozen (`frozen`), the encoder learning. The two arms repeat session 8's
# collapsed controls `finetune_shared` (the session-7 reward) and `finetune_task_only` (task terms only) with that
# one change. Results in experiments/results-history.md ("Session 9").
name: laptop_s9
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

  finetune_encoder:  # laptop_s8's finetune_shared, the memory and the head frozen
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {frozen: [memory, mlp]}
  finetune_encoder_task:  # laptop_s8's finetune_task_only, the memory and the head frozen
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config:
      frozen: [memory, mlp]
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
  evaluate_encoder:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_encoder}", "${finetune_encoder_task}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables]}

  # Both collapsed as before (training success 0.4 -> 0.06 / 0.08 from PPO iteration ~60-90), the encoder learning
  # alone. In every arm training success first rose (encoder_task, PPO iterations 15-75: walk 0.35 -> 0.59, climb
  # 0.59 -> 0.86) and then fell. Stop while it is up: 45 PPO iterations, whole actor and encoder only
  finetune_task_short:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {iterations: 45, env: *task_only}
  finetune_encoder_task_short:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {iterations: 45, frozen: [memory, mlp], env: *task_only}
  evaluate_short:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_task_short}", "${finetune_encoder_task_short}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables]}

  # At 45 PPO iterations the mean action is already lost (climb 47 -> 5 / 17 %, tables 94 -> 6 / 5 %), while the
  # sampled one holds (`parkour evaluate ... --sampled`, difficulty 0.1: encoder-only climb 80 %, tables 92 %): PPO
  # at sigma 0.15 teaches the student to rely on its noise, as the laptop walk expert once did. A smaller sigma
  finetune_std05:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {init_std: 0.05, env: *task_only}
  finetune_std10:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {init_std: 0.1, env: *task_only}
  evaluate_std:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_std10}", "${finetune_std05}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables]}

  # sigma 0.1 kept the student on the mix (evaluate_std). The paper's repeated fine-tuning from it: climb down on
  # stones (no expert, never seen) in the old mix and alone, the same recipe
  finetune_stones_mix:
    kind: finetune
    inputs: {start: "${finetune_std10}"}
    config:
      init_std: 0.1
      terrains: {walk: 0.2, climb: 0.2, jump: 0.1, parkour_line: 0.1, climb_down_stones: 0.4}
      env: *task_only
  # v1 of this stage ran with the defaults' mix merged in (a loader bug, fixed: a stage's terrains now replace them)
  finetune_stones_alone:
    kind: finetune
    inputs: {start: "${finetune_std10}"}
    config: {init_std: 0.1, terrains: {climb_down_stones: 1.0}, env: *task_only}
  evaluate_stones:
    kind: evaluate
    inputs: {policies: ["${distill6_det_start}", "${finetune_std10}", "${finetune_stones_mix}",
                        "${finetune_stones_alone}"]}
    config: {terrains: [climb_down_stones, walk, climb, jump, parkour_line, tables],
             terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, tables: 0.15, climb_down_stones: 0.1}}

  # sigma 0.1 raised walk, the parkour line and tables (unseen) but lost climb (47 -> 5 %; its training success
  # 0.89 -> 0.34 while walk's rose). Climb at a larger share of the mix, and the motor part (memory, head) kept
  finetune_std10_climb:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {init_std: 0.1, terrains: {walk: 0.2, climb: 0.4, jump: 0.2, parkour_line: 0.2}, env: *task_only}
  finetune_std10_encoder:
    kind: finetune
    inputs: {start: "${distill6_det_start}"}
    config: {init_std: 0.1, frozen: [memory, mlp], env: *task_only}
  # not run as a stage: the two fine-tunings above were registered under keys from a moment when the code default
  # std was 0.1; evaluated with `parkour evaluate` instead (experiments/results-history.md, session 9)
  evaluate_climb:
    kind: evaluate
    inputs: {policies: ["${finetune_std10}", "${finetune_std10_climb}", "${finetune_std10_encoder}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables]}
