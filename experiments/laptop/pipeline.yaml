# full.yaml's experiment at laptop scale (2 CPU cores, no GPU): the runs behind experiments/results-history.md (issue 5).
#   walk expert (committed: checkpoints/lt_expert_walk, made by experiments/laptop_walk/pipeline.yaml) -> climb, jump, tables
#   experts (initialised from walk, as the paper starts low wall from climb) -> distill -> fine-tune on those +
#   parkour line + a scan -> repeated fine-tune on climb down on stones (with the old-terrain mix, and alone) ->
#   success-rate matrix, each terrain at the top of its laptop-scale range.
# Expert reward tuning (the paper: "each of the expert skills requires a specialized curriculum, reward-tuning"),
# measured in experiments/results-history.md: the untrained robot falls within seconds, and with Table 2's -2000 termination and
# negative per-step totals, standing still is what PPO finds first. So the experts here use legged_gym's
# only-positive clip, an exploration term (legged_gym's velocity-tracking kernel towards the target, faded out as
# success reaches 50 %, as Rudin et al. 2022 do) with the regularizers at 10 % until then, no termination penalty
# (a fall ends the episode and the reward that would have followed), a 70 deg fall limit, stiffer joint PD (150/4:
# 5x fewer falls under random actions than 80/2) and an initial action std of 0.5 (laptop_walk.yaml has the
# same block, less `unclipped`, which came later). Fine-tuning uses the rewards the experts end with. Registered
# names get the prefix `lt_`.
name: laptop
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  expert:
    num_envs: 256
    iterations: 250  # two stages side by side at one thread each: ~15 min (experiments/results-history.md)
    # std after init_from: the walk expert had come to rely on its 0.3 std (sampled actions 94 % success on
    # difficulty 0, its mean 0 %), so the later experts train at a smaller one
    init_from_std: 0.2
    checkpoint_every: 25
    eval_episodes: 0  # success at difficulty 0.9 comes from the evaluate stages
    env:
      num_rows: 10
      rewards:
        only_positive: true
        # the task penalties stay outside the clip: inside it `dont_wait` vanished and the walk expert learned to
        # stop ~0.8 m short of the target after ~5 s, far from the target or not (experiments/results-history.md)
        unclipped: [termination, dont_wait, stand_at_target]
        # fade the exploration term out only as success nears 100 % (Rudin et al.: 50 %): with it gone at 50 %
        # the walk expert crept at just above dont_wait's 0.2 m/s and arrived late (experiments/results-history.md)
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
    ppo:
      init_std: 0.5
      desired_kl: 0.04  # rsl_rl's 0.01 suits std ~1; KL grows as 1/std^2
      entropy_coef: 0.001  # at 0.005 the std doubled (0.46 -> 0.92) over iterations 300-500 and the reward fell
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]
  # every stage simulates the same robot (a policy trained on other PD gains is refused) under the same terminations:
  # the experts' gaits swing joints past 8.5 rad/s, which Table 2 terminates (0 % success at difficulty 0 with it,
  # 34 % without, experiments/results-history.md); at laptop scale the limit stays a penalty (joint_velocity_limit) only. The
  # obstacle terrains keep their laptop-scale difficulty ranges (set per stage) in every mixed world.
  distill:
    env:
      num_rows: 10
      difficulty_ranges: &laptop_ranges
        climb: [0.0, 0.3]
        jump: [0.0, 0.3]
        tables: [0.0, 0.5]
        parkour_line: [0.0, 0.3]
        climb_down_stones: [0.0, 0.3]
  # fine-tuning: the rewards the experts ended with (exploration faded out, regularizers at full weight)
  finetune:
    env:
      num_rows: 10
      difficulty_ranges: *laptop_ranges
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        weights: {termination: 0.0}
  evaluate:
    # each terrain at the top of its laptop-scale range (walk: the issue's 0.9)
    terrain_difficulty: {climb: 0.3, jump: 0.3, tables: 0.5, parkour_line: 0.3, climb_down_stones: 0.3,
                         rock_pile: 0.3, low_wall: 0.3, gap_climb: 0.3, arranged_rocks: 0.3}

stages:
  expert_walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk}}
  expert_walk_tuned:  # 200 more iterations of walk: unclipped task penalties, late fade, smaller std
    kind: expert
    config: {terrains: {walk: 1.0}, iterations: 200, init_from_std: 0.15}
    inputs: {init_from: "${expert_walk}"}

  # obstacle experts start from walk (as the paper starts low wall from climb), on laptop-scale ranges:
  # climb 0.10-0.37 m boxes, jump 0.10-0.37 m gaps, tables 0.85-0.65 m clearance (ANYmal's back is ~0.7 m up)
  expert_climb:
    kind: expert
    config: {terrains: {climb: 1.0}, env: {difficulty_ranges: {climb: [0.0, 0.3]}}}
    inputs: {init_from: "${expert_walk}"}
  expert_jump:
    kind: expert
    config: {terrains: {jump: 1.0}, env: {difficulty_ranges: {jump: [0.0, 0.3]}}}
    inputs: {init_from: "${expert_walk}"}
  expert_tables:
    kind: expert
    config: {terrains: {tables: 1.0}, env: {difficulty_ranges: {tables: [0.0, 0.5]}}}
    inputs: {init_from: "${expert_walk}"}

  # the tables expert never succeeded (0 % in training; it sees the table top as a wall, experiments/results-history.md): with
  # it, the imitation loss on tables rose from 1 to 8 over 175 iterations and dragged the others, so the student
  # learns from the three experts that walk
  distill:
    kind: distill
    inputs: {experts: ["${expert_walk_tuned}", "${expert_climb}", "${expert_jump}"]}
    config:
      terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
      num_envs: 128
      iterations: 300  # ~1.3 s each on 2 cores
      action_noise_std: 0.2
      distill: {num_learning_epochs: 1, gradient_length: 24}  # the default then (session 4: 4 x 8, laptop_continue)

  finetune:
    kind: finetune
    inputs: {start: "${distill}"}
    config:
      terrains: {walk: 0.3, climb: 0.2, jump: 0.2, parkour_line: 0.15, scan: 0.15}
      num_envs: 128
      critic_warmup_iterations: 15
      iterations: 80
      learning_rate: 1.0e-4
      init_std: 0.15  # small (the paper); at 0.3 the walk expert came to rely on its noise

  # the paper's repeated fine-tuning: the new terrain in the old mix (the paper: 3 % of the samples; here 20 %,
  # for a 35-iteration budget), and alone
  finetune_down_stones_mix:
    kind: finetune
    inputs: {start: "${finetune}"}
    config:
      terrains: {walk: 0.25, climb: 0.15, jump: 0.15, parkour_line: 0.15, scan: 0.1, climb_down_stones: 0.2}
      num_envs: 128
      critic_warmup_iterations: 5
      iterations: 30
      learning_rate: 1.0e-4
      init_std: 0.15
  finetune_down_stones_alone:
    kind: finetune
    inputs: {start: "${finetune}"}
    config:
      terrains: {climb_down_stones: 1.0}
      num_envs: 128
      critic_warmup_iterations: 5
      iterations: 30
      learning_rate: 1.0e-4
      init_std: 0.15

  evaluate:
    kind: evaluate
    inputs:
      policies: ["${expert_walk}", "${expert_walk_tuned}", "${expert_climb}", "${expert_jump}", "${expert_tables}",
                 "${distill}", "${finetune}", "${finetune_down_stones_mix}", "${finetune_down_stones_alone}"]
    config:
      terrains: [walk, climb, jump, tables, parkour_line, scan, climb_down_stones, rock_pile, low_wall]
      difficulty: 0.9
      episodes: 60
      num_envs: 60

  # the same matrix a third of the way into each laptop range (walk 0.3), where the experts do succeed
  evaluate_easy:
    kind: evaluate
    inputs:
      policies: ["${expert_walk}", "${expert_walk_tuned}", "${expert_climb}", "${expert_jump}", "${expert_tables}",
                 "${distill}", "${finetune}", "${finetune_down_stones_mix}", "${finetune_down_stones_alone}"]
    config:
      terrains: [walk, climb, jump, tables, parkour_line, scan, climb_down_stones, rock_pile, low_wall]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, jump: 0.1, tables: 0.15, parkour_line: 0.1, climb_down_stones: 0.1,
                           rock_pile: 0.1, low_wall: 0.1}
      episodes: 40
      num_envs: 40
