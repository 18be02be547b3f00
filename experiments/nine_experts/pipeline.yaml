# The experts the committed set lacked (climb down, tables, rock pile, low wall, beams), each on a narrow laptop
# range, from the committed walk or climb expert, with the recipe of laptop_experts.yaml (whose defaults this file
# repeats: a pipeline file stands alone). The committed walk expert at difficulty 0 (16-32 roll-outs, `parkour
# evaluate`): climb down 0 % (it stops at the edge of the 0.10 m step), tables 0 %, rock pile 9 %, low wall 0 %,
# beams 0 %. `ranges.py` judges each expert against it over the expert's range.
#   - climb down: 0.10-0.37 m drops over difficulty 0-0.3
#   - rock pile: 0.10-0.37 m piles of 0.25-0.31 m boulders (the first run, on 0.30-0.51 m piles, never succeeded:
#     78 % falls at difficulty 0; terrains/rocks.py's easiest pile is 0.10 m since); the walk expert: 9 % at 0
#   - beams: 1.00-0.76 m wide, 0-0.12 m lateral offset over difficulty 0-0.3 (a first run on 0.60 m beams, from the
#     stepping-stones expert, never crossed in 150 iterations: both experts fell off within 1.5-3 s of the start;
#     terrains/sparse.py's first row is 1 m wide since); the walk expert: 0 % at 0. On 1 m beams too it stayed at
#     0-1 % training success for 143 iterations, and was stopped there: no beams expert was committed
#   - tables: 0.85-0.65 m clearance over difficulty 0-0.5; the elevation map holds the ground under a table top
#     (terrains/mesh.py OVERHANG_CLEARANCE), so the expert is not shown a wall where it must crouch
#   - low wall: from the climb expert, as the paper does; 0.10-0.28 m walls over difficulty 0-0.3 (the first row
#     was 0.20 m, where no expert learned in 550 iterations, experiments/laptop_continue); the walk expert: 0 % at 0
# Run at one thread, so the stages go one after another (this run ran them two at a time, in separate processes
# with --stage; the continuations climb_down2 and tables2 as `parkour stage run` with their stages' configs):
#   PARKOUR_HOME=/tmp/nine parkour pipeline run experiments/nine_experts/pipeline.yaml
name: nine_experts
name_prefix: lt_
executor: {kind: local, threads: 1}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  expert:
    num_envs: 256
    iterations: 300
    init_from_std: 0.2
    checkpoint_every: 25
    eval_episodes: 0
    env:
      num_rows: 10
      rewards:
        only_positive: true
        unclipped: [termination, dont_wait, stand_at_target]
        exploration_fade_success: 1.0
        penalty_start_scale: 0.1
        weights: {velocity_to_target: 3.0, termination: 0.0}
    ppo:
      init_std: 0.5
      desired_kl: 0.04
      entropy_coef: 0.001
      num_learning_epochs: 4
      actor_hidden_dims: [256, 128, 64]
      critic_hidden_dims: [256, 128, 64]

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}

  expert_climb_down:
    kind: expert
    config: {terrains: {climb_down: 1.0}, env: {difficulty_ranges: {climb_down: [0.0, 0.3]}}}
    inputs: {init_from: "${walk_start}"}
  expert_rock_pile:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, env: {difficulty_ranges: {rock_pile: [0.0, 0.3]}}}
    inputs: {init_from: "${walk_start}"}
  expert_beams:
    kind: expert
    config: {terrains: {beams: 1.0}, env: {difficulty_ranges: {beams: [0.0, 0.3]}}}
    inputs: {init_from: "${walk_start}"}
  expert_tables:
    kind: expert
    config: {terrains: {tables: 1.0}, env: {difficulty_ranges: {tables: [0.0, 0.5]}}}
    inputs: {init_from: "${walk_start}"}
  expert_low_wall:
    kind: expert
    config: {terrains: {low_wall: 1.0}, env: {difficulty_ranges: {low_wall: [0.0, 0.3]}}}
    inputs: {init_from: "${climb_start}"}
  # climb down after 300 iterations: 31 % at difficulty 0.1, timing out 0.4 m short of the target (the walk
  # expert's habit); its curriculum had reached row 1.4 of 10 and fallen back: 400 more from where it stopped
  expert_climb_down2:
    kind: expert
    config: {terrains: {climb_down: 1.0}, iterations: 400, init_from_std: null,
             env: {difficulty_ranges: {climb_down: [0.0, 0.3]}}}
    inputs: {init_from: "${expert_climb_down}"}
  # tables after 300 iterations: 62 / 81 / 12 % at difficulty 0 / 0.25 / 0.45 (the walk expert 0 %): 200 more
  expert_tables2:
    kind: expert
    config: {terrains: {tables: 1.0}, iterations: 200, init_from_std: null,
             env: {difficulty_ranges: {tables: [0.0, 0.5]}}}
    inputs: {init_from: "${expert_tables}"}

  # The second round, from the packed first-round experts (checkpoints/), after `ranges.py 32` judged them (its
# first version, one expert and the walk expert per call; docs/results.md has the current one's table):
  # climb down 47 / 56 / 9 % at difficulty 0 / 0.1 / 0.2, tables 75 / 75 / 9 % at 0 / 0.25 / 0.45, rock pile
  # 75 / 34 / 3 % at 0 / 0.1 / 0.2, low wall 25 / 0 / 0 %: each trained on from where it stopped
  climb_down2_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down2}}
  tables2_start: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  rock_pile_start: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile}}
  low_wall_start: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall}}
  stones_start: {kind: import, config: {path: ../../checkpoints/lt_expert_stones3}}
  expert_climb_down3:
    kind: expert
    config: {terrains: {climb_down: 1.0}, iterations: 400, init_from_std: null,
             env: {difficulty_ranges: {climb_down: [0.0, 0.3]}}}
    inputs: {init_from: "${climb_down2_start}"}
  # tables3 collapsed: 12 / 12 / 3 % at 0 / 0.25 / 0.45 (ranges.py's first version; tables2, its start,
  # 75 / 75 / 9 %); training success fell from 30 % to 8-16 % over its 300 iterations. Not committed: tables2
  # is the expert
  expert_tables3:
    kind: expert
    config: {terrains: {tables: 1.0}, iterations: 300, init_from_std: null,
             env: {difficulty_ranges: {tables: [0.0, 0.5]}}}
    inputs: {init_from: "${tables2_start}"}
  expert_rock_pile2:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, iterations: 400, init_from_std: null,
             env: {difficulty_ranges: {rock_pile: [0.0, 0.3]}}}
    inputs: {init_from: "${rock_pile_start}"}
  expert_low_wall2:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 400, init_from_std: null,
             env: {difficulty_ranges: {low_wall: [0.0, 0.3]}}}
    inputs: {init_from: "${low_wall_start}"}
  # beams again, on the 1 m first row and from the stepping-stones expert (the walk expert stands still before the
  # pit: `parkour video` at difficulty 0), 500 iterations
  expert_beams2:
    kind: expert
    config: {terrains: {beams: 1.0}, iterations: 500, env: {difficulty_ranges: {beams: [0.0, 0.3]}}}
    inputs: {init_from: "${stones_start}"}
  # low_wall2 succeeds on the 0.10 m wall (73-86 %) and not on the 0.16 m one (difficulty 0.1: 2-3 %), and every
  # small-std continuation of it on [0, 0.15] ended walking past the goal (small_std.yaml): its own recipe for 300
  # more iterations on [0, 0.1], the rows next to the one it has. Measured (docs/results.md, 64 roll-outs a cell):
  # 52-64 / 55 / 53-58 % at difficulty 0 / 0.05 / 0.1 against low_wall2's 73-83 / 33 / 0-5 %; committed as
  # lt_expert_low_wall9
  low_wall2_start: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall2}}
  expert_low_wall9:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 300, init_from_std: null,
             env: {difficulty_ranges: {low_wall: [0.0, 0.1]}}}
    inputs: {init_from: "${low_wall2_start}"}
  low_wall9_start: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall9}}
  # low_wall9 stands still 0.3-0.45 m from the target in 31 / 50 % of its roll-outs at difficulty 0 / 0.1
  # (scripts/episode_ends.py), climb down's old habit: climb_down11's cure (the position and heading rewards over
  # the last 2 s, stand_at_target at a fifth), 300 more iterations on the same rows. Measured: 44 / 38 % at 0 / 0.1
  expert_low_wall10:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 300, init_from_std: null,
             env: {difficulty_ranges: {low_wall: [0.0, 0.1]},
                   rewards: &window {weights: {stand_at_target: -0.1}, tracking_window_s: 2.0}}}
    inputs: {init_from: "${low_wall9_start}"}  # ran from the cached expert_low_wall9, the same files
  # and from low_wall9: 200 more iterations of its recipe, and the same with the position reward three times as
  # steep (1 - 1.5 d: 0.48 of the full reward at 0.35 m where Table 2's 1 - 0.5 d pays 0.83). Measured at
  # 0 / 0.05 / 0.1: low_wall11 30 / 23 / 11 %, low_wall12 36 / 28 / 16 %: both below low_wall9, neither committed
  expert_low_wall11:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 200, init_from_std: null,
             env: {difficulty_ranges: {low_wall: [0.0, 0.1]}}}
    inputs: {init_from: "${low_wall9_start}"}
  expert_low_wall12:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 200, init_from_std: null,
             env: {difficulty_ranges: {low_wall: [0.0, 0.1]}, rewards: {track_position_slope: 1.5}}}
    inputs: {init_from: "${low_wall9_start}"}
  # low_wall9's training success swung between 0 and 65 % from one 25-iteration block to the next while the KL
  # schedule took its rate as high as 8.6e-4: the same 300 iterations from it at two fixed rates, its std kept
  expert_low_wall13:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 300, init_from_std: null,
             ppo: &fixed_rate {schedule: fixed, learning_rate: 1.0e-4}, env: {difficulty_ranges: {low_wall: [0.0, 0.1]}}}
    inputs: {init_from: "${low_wall9_start}"}
  expert_low_wall14:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 300, init_from_std: null,
             ppo: {schedule: fixed, learning_rate: 3.0e-5}, env: {difficulty_ranges: {low_wall: [0.0, 0.1]}}}
    inputs: {init_from: "${low_wall9_start}"}
  # low_wall13 (1e-4) at 0 / 0.05 / 0.1: 80 / 72 / 55 %, low_wall14 (3e-5) 77 / 72 / 53 %, low_wall9 in the same
  # calls 61 / 52 / 56 %: low_wall13 is committed (lt_expert_low_wall13). 300 more at 1e-4 from it: 75 / 66 / 70 %,
  # low_wall13 83 / 83 / 69 % in the same calls; not committed
  expert_low_wall15:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate, env: {difficulty_ranges: {low_wall: [0.0, 0.1]}}}
    inputs: {init_from: "${expert_low_wall13}"}
  # stepping stones: lt_expert_stones3 at 65 (56-73) / 6 % at difficulty 0 / 0.1 (ranges.py, 128 roll-outs; 86-91 %
  # at 0 on the fixed courses of its time): low_wall13's fixed 1e-4, and the same with the walk expert's cure for
  # stopping short (the position and heading rewards over the last 2 s, stand_at_target at -0.1), on 0-0.1
  stones3_start: {kind: import, config: {path: ../../checkpoints/lt_expert_stones3}}
  expert_stones4:
    kind: expert
    config: {terrains: {stepping_stones: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate, env: {difficulty_ranges: {stepping_stones: [0.0, 0.1]}}}
    inputs: {init_from: "${stones3_start}"}
  expert_stones5:
    kind: expert
    config: {terrains: {stepping_stones: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate,
             env: {difficulty_ranges: {stepping_stones: [0.0, 0.1]},
                   rewards: *window}}
    inputs: {init_from: "${stones3_start}"}
  # at 0 / 0.1 (128 roll-outs, one call, ranges.py): stones3 67 / 9 %, stones4 75 / 30 %, stones5 77 / 27 %:
  # stones5 is committed (lt_expert_stones5)
  # rock pile: lt_expert_rock_pile5 at 78 / 34 % at 0 / 0.1 (ranges.py, 128 roll-outs), the walk expert 21 / 23 %:
  # stones4's and stones5's recipes from it, on 0-0.1
  rock_pile5_start: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile5}}
  expert_rock_pile6:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate, env: {difficulty_ranges: {rock_pile: [0.0, 0.1]}}}
    inputs: {init_from: "${rock_pile5_start}"}
  expert_rock_pile7:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate,
             env: {difficulty_ranges: {rock_pile: [0.0, 0.1]},
                   rewards: *window}}
    inputs: {init_from: "${rock_pile5_start}"}
  # one call (ranges.py, 128 roll-outs) at 0 / 0.1: rock_pile6 80 / 52 %, rock_pile7 77 / 33 %, rock_pile5 80 / 41 %,
  # the walk expert 19 / 29 %: neither committed
  # stepping stones, 300 more of each recipe on from stones4 and stones5
  expert_stones6:
    kind: expert
    config: {terrains: {stepping_stones: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate,
             env: {difficulty_ranges: {stepping_stones: [0.0, 0.1]},
                   rewards: *window}}
    inputs: {init_from: "${expert_stones5}"}
  expert_stones7:
    kind: expert
    config: {terrains: {stepping_stones: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate, env: {difficulty_ranges: {stepping_stones: [0.0, 0.1]}}}
    inputs: {init_from: "${expert_stones4}"}
  # one call (ranges.py, 128 roll-outs) at 0 / 0.1: stones7 89 / 21 % (committed as lt_expert_stones7), stones6
  # 73 / 27 %, stones5 77 / 29 %, stones3 66 / 7 %
  # rock pile: 300 more from rock_pile6 (stones7's road: 600 at a fixed 1e-4 in all), and the same at 3e-5.
  # One call (ranges.py, 128 roll-outs) at 0 / 0.1: rock_pile9 89 / 64 %, rock_pile8 83 / 54, rock_pile6 91 / 62,
  # rock_pile5 84 / 45, the walk expert 20 / 24 %; 256 at seed 1: rock_pile9 91 / 64, rock_pile6 90 / 52,
  # rock_pile5 77 / 46: rock_pile9 is committed (lt_expert_rock_pile9)
  expert_rock_pile8:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate, env: {difficulty_ranges: {rock_pile: [0.0, 0.1]}}}
    inputs: {init_from: "${expert_rock_pile6}"}
  expert_rock_pile9:
    kind: expert
    config: {terrains: {rock_pile: 1.0}, iterations: 300, init_from_std: null,
             ppo: {schedule: fixed, learning_rate: 3.0e-5}, env: {difficulty_ranges: {rock_pile: [0.0, 0.1]}}}
    inputs: {init_from: "${expert_rock_pile6}"}
  # the low wall and climb down on from the matrix's experts: rock_pile9's last step (300 at a fixed 3e-5) for the
  # low wall; the fixed 1e-4 with climb_down11's own rewards for climb down (it trained at 1e-5 and std 0.08).
  # ranges.py (128 roll-outs, one call a terrain) at 0 / 0.05 / 0.1: low_wall16 88 / 83 / 77 %, low_wall13
  # 78 / 73 / 66 %; at 0 / 0.05, 256 roll-outs, seed 1, --alone: 83 / 82 against 82 / 74 %: low_wall16 is committed
  # (lt_expert_low_wall16). climb_down12 47 / 66 % at 0 / 0.1 against climb_down11's 73 / 77 %: not committed
  low_wall13_start: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall13}}
  climb_down11_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down11}}
  expert_low_wall16:
    kind: expert
    config: {terrains: {low_wall: 1.0}, iterations: 300, init_from_std: null,
             ppo: {schedule: fixed, learning_rate: 3.0e-5}, env: {difficulty_ranges: {low_wall: [0.0, 0.1]}}}
    inputs: {init_from: "${low_wall13_start}"}
  expert_climb_down12:
    kind: expert
    config: {terrains: {climb_down: 1.0}, iterations: 300, init_from_std: null,
             ppo: *fixed_rate, env: {difficulty_ranges: {climb_down: [0.0, 0.3]}, rewards: *window}}
    inputs: {init_from: "${climb_down11_start}"}
