# Session 7 of issue 5: why the three-expert student climbs and jumps only with its noise. lt_distill6 (session 6)
# succeeds on climb @ 0.1 in 3 % of episodes with its mean action and in 73 % with actions drawn at its sigma 0.2;
# its deterministic episodes mostly time out ~0.5 m from the target, in front of the box. DAgger labelled only the
# states its noisy actions reached (sigma 0.2 on every env). Both arms below continue lt_distill6 for 150 more
# iterations with the same experts and settings; in one, half of the envs act with the student's mean. If that arm
# climbs with its mean and the other does not, the gap was the states DAgger never labelled, not more training.
# Stages below were added as the results came in (each block says why): longer runs and a larger noise-free share,
# repeated fine-tuning on climb_down_stones, more jump in the world, a longer critic warm-up.
# Results in experiments/results-history.md ("Session 7").
name: laptop_s7
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  distill:
    num_envs: 128
    action_noise_std: 0.2
    checkpoint_every: 25
    iterations: 150
    terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
    distill: {learning_rate: 5.0e-4}
    env: &env
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3]}
  finetune:  # session 6's recipe (finetune6): the experts' reward, KL-adaptive steps from 1e-4, 15 + 80 iterations
    num_envs: 128
    critic_warmup_iterations: 15
    iterations: 80
    learning_rate: 1.0e-4
    init_std: 0.15
    ppo: {schedule: adaptive, desired_kl: 0.01}
    env:
      <<: *env
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3], climb_down_stones: [0.0, 0.3]}
      initial_max_row: 4
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
  evaluate:
    difficulty: 0.3
    terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1}
    episodes: 64
    num_envs: 64

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  jump6_start: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  distill6_start: {kind: import, config: {path: ../../checkpoints/lt_distill6}}

  distill6_more:  # the control: 150 more iterations of the same DAgger
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"], start: "${distill6_start}"}
  distill6_det:  # the same, half of the envs acting with the student's mean
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"], start: "${distill6_start}"}
    config: {deterministic_fraction: 0.5}

  evaluate_det:
    kind: evaluate
    inputs: {policies: ["${distill6_start}", "${distill6_more}", "${distill6_det}"]}
    config: {terrains: [walk, climb, jump, parkour_line]}

  # distill6_det climbs with its mean (50 % on climb @ 0.1, against 12.5 % for distill6_more and 1.6 % at the start);
  # jump stayed at 0-5 % in all three. 300 more iterations of it, at the same and at a larger noise-free share:
  distill6_det2:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"], start: "${distill6_det}"}
    config: {deterministic_fraction: 0.5, iterations: 300}
  distill6_det75:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"], start: "${distill6_det}"}
    config: {deterministic_fraction: 0.75, iterations: 300}
  evaluate_det2:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${climb_start}", "${jump6_start}", "${distill6_start}", "${distill6_det}",
                        "${distill6_det2}", "${distill6_det75}"]}
    config: {terrains: [walk, climb, jump, parkour_line, tables], terrain_difficulty: {tables: 0.15}}

  # repeated fine-tuning (the paper's climb down on stones, a terrain no expert or student has seen) from the
  # student that climbs (distill6_det: as good on climb as distill6_det2 and det75, better on walk), with the old
  # terrains in the mix and on the new terrain alone
  finetune_down_stones_mix:
    kind: finetune
    inputs: {start: "${distill6_det}"}
    config: {terrains: {walk: 0.2, climb: 0.2, jump: 0.1, parkour_line: 0.1, climb_down_stones: 0.4}}
  finetune_down_stones_alone:
    kind: finetune
    inputs: {start: "${distill6_det}"}
    config: {terrains: {climb_down_stones: 1.0}}
  evaluate_down_stones:
    kind: evaluate
    inputs: {policies: ["${distill6_det}", "${finetune_down_stones_mix}", "${finetune_down_stones_alone}"]}
    config:
      terrains: [climb_down_stones, walk, climb, jump, parkour_line]
      terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, climb_down_stones: 0.1}

  # jump did not move in any arm (0-3 %; its imitation loss 3-5x the others'): is it just under-sampled? The same
  # continuation from distill6_det with jump at twice and four times the share of the world
  distill6_jump2:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"], start: "${distill6_det}"}
    config: {terrains: {walk: 1.0, climb: 1.0, jump: 2.0}, deterministic_fraction: 0.5}
  distill6_jump4:
    kind: distill
    inputs: {experts: ["${walk_start}", "${climb_start}", "${jump6_start}"], start: "${distill6_det}"}
    config: {terrains: {walk: 1.0, climb: 1.0, jump: 4.0}, deterministic_fraction: 0.5}
  evaluate_jump:
    kind: evaluate
    inputs: {policies: ["${distill6_det}", "${distill6_jump2}", "${distill6_jump4}"]}
    config: {terrains: [jump, climb, walk, tables, parkour_line], terrain_difficulty: {tables: 0.15}}

  # the mix lost walk and climb (59 -> 0 %, 53 -> 0 %) in 15 warm-up + 80 PPO iterations. Is the critic the reason
  # (15 warm-up iterations)? The same mix after a 50-iteration warm-up, and after it with a 3x smaller KL target
  finetune_mix_w50:
    kind: finetune
    inputs: {start: "${distill6_det}"}
    config:
      terrains: {walk: 0.2, climb: 0.2, jump: 0.1, parkour_line: 0.1, climb_down_stones: 0.4}
      critic_warmup_iterations: 50
  finetune_mix_w50_kl:
    kind: finetune
    inputs: {start: "${distill6_det}"}
    config:
      terrains: {walk: 0.2, climb: 0.2, jump: 0.1, parkour_line: 0.1, climb_down_stones: 0.4}
      critic_warmup_iterations: 50
      ppo: {schedule: adaptive, desired_kl: 0.003}
  evaluate_mix:
    kind: evaluate
    inputs: {policies: ["${distill6_det}", "${finetune_down_stones_mix}", "${finetune_mix_w50}",
                        "${finetune_mix_w50_kl}"]}
    config:
      terrains: [climb_down_stones, walk, climb, jump, parkour_line]
      terrain_difficulty: {climb: 0.1, jump: 0.1, parkour_line: 0.1, climb_down_stones: 0.1}
