# The paper's pipeline at paper scale (Rudin et al., "Parkour in the wild"):
#   9 expert skills (PPO on elevation maps; low wall starts from climb)
#   -> multi-expert DAgger into one depth student (the foundation policy)
#   -> RL fine-tuning of the student on the 9 expert terrains + parkour line + scans (the scan family's training
#      part; its held-out part, scan_test, is only evaluated)
#   -> success-rate matrix of every policy on every terrain (Table 3's layout).
#
# Compute needs (environment steps = num_envs x 24 steps/iteration x iterations; rates measured on 2 CPU cores;
# a Ray cluster runs the 9 experts side by side):
#   experts    9 x 4096 x 24 x 1500 = 9 x 147 M steps  at ~6.5k steps/s per 2 cores  ~ 6.3 h each, ~57 core-pair-hours
#   distill    4096 x 24 x 1000     = 98 M steps       at ~1.7k steps/s (4 depth cameras)             ~ 16 h
#   finetune   4096 x 24 x 1500     = 147 M steps      at ~0.65k steps/s (CNN + LSTM student)         ~ 63 h
#   evaluate   11 policies x 16 terrains x 1000 episodes (~500 steps each)  ~ 88 M steps             ~ 5.3 h
#   In total ~140 h on one 2-core machine; ~10 h on a 16-node Ray cluster (`parkour pipeline run pipelines/full.yaml
#   --executor ray` with RAY_ADDRESS set). Memory: ~2 GB per 4096-env expert, ~6 GB for distillation (depth buffers).
# A re-run reuses every finished stage (content keys) and resumes an interrupted one from its last checkpoint.
name: full
executor: local

defaults:
  expert: {num_envs: 4096, iterations: 1500}

stages:
  expert_walk: {kind: expert, config: {terrains: {walk: 1.0}}}
  expert_climb: {kind: expert, config: {terrains: {climb: 1.0}}}
  expert_climb_down: {kind: expert, config: {terrains: {climb_down: 1.0}}}
  expert_jump: {kind: expert, config: {terrains: {jump: 1.0}}}
  expert_tables: {kind: expert, config: {terrains: {tables: 1.0}}}
  expert_rock_pile: {kind: expert, config: {terrains: {rock_pile: 1.0}}}
  expert_low_wall:  # the paper initialises the low-wall skill with the climbing policy
    kind: expert
    config: {terrains: {low_wall: 1.0}}
    inputs: {init_from: "${expert_climb}"}
  expert_beams: {kind: expert, config: {terrains: {beams: 1.0}}}
  expert_stepping_stones: {kind: expert, config: {terrains: {stepping_stones: 1.0}}}

  distill:  # the foundation policy: each env labelled by its own terrain's expert
    kind: distill
    inputs:
      experts: ["${expert_walk}", "${expert_climb}", "${expert_climb_down}", "${expert_jump}", "${expert_tables}",
                "${expert_rock_pile}", "${expert_low_wall}", "${expert_beams}", "${expert_stepping_stones}"]
    config:
      terrains: {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                 beams: 1.0, stepping_stones: 1.0}
      num_envs: 4096
      iterations: 1000
      action_noise_std: 0.2

  finetune:  # RL fine-tuning: critic warm-up, then PPO at 1/10 of the expert learning rate with a small initial std
    kind: finetune
    inputs: {start: "${distill}"}
    config:
      terrains: {walk: 0.07, climb: 0.07, climb_down: 0.07, jump: 0.07, tables: 0.07, rock_pile: 0.07,
                 low_wall: 0.07, beams: 0.07, stepping_stones: 0.07, parkour_line: 0.15, scan: 0.11, rubble: 0.11}
      num_envs: 4096
      critic_warmup_iterations: 100
      iterations: 1500
      learning_rate: 1.0e-4
      init_std: 0.1  # at 0.15 the student comes to rely on its action noise: its mean action loses climb

  evaluate:  # Table 3: experts, foundation and fine-tuned policy on seen, fine-tuning and unseen terrains
    kind: evaluate
    inputs:
      policies: ["${expert_walk}", "${expert_climb}", "${expert_climb_down}", "${expert_jump}", "${expert_tables}",
                 "${expert_rock_pile}", "${expert_low_wall}", "${expert_beams}", "${expert_stepping_stones}",
                 "${distill}", "${finetune}"]
    config:
      terrains: [walk, climb, climb_down, jump, tables, rock_pile, low_wall, beams, stepping_stones, parkour_line, scan,
                 rubble, scan_test, arranged_rocks, gap_climb, climb_down_stones]
      difficulty: 0.9
      episodes: 1000
