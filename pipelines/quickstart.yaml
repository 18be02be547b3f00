# full.yaml's shape at tiny budgets, every stage from scratch: 9 experts (low wall from climb) -> distill ->
# fine-tune on the 9 + parkour line + scans -> success-rate matrix on all 15 terrains. About 8 min on 2 CPU cores,
# two stages at a time. The policies are untrained (every rate is 0 %); the point is the flow, the registry, the
# lineage and the report. `make demo` (demo.yaml) starts from trained experts instead.
# Registered names get the prefix `qs_` so they do not mix with full-scale versions.
name: quickstart
name_prefix: qs_
executor: local

defaults:
  expert: {num_envs: 64, iterations: 6, eval_episodes: 4, env: {num_rows: 3}}

stages:
  expert_walk: {kind: expert, config: {terrains: {walk: 1.0}}}
  expert_climb: {kind: expert, config: {terrains: {climb: 1.0}}}
  expert_climb_down: {kind: expert, config: {terrains: {climb_down: 1.0}}}
  expert_jump: {kind: expert, config: {terrains: {jump: 1.0}}}
  expert_tables: {kind: expert, config: {terrains: {tables: 1.0}}}
  expert_rock_pile: {kind: expert, config: {terrains: {rock_pile: 1.0}}}
  expert_low_wall:
    kind: expert
    config: {terrains: {low_wall: 1.0}}
    inputs: {init_from: "${expert_climb}"}
  expert_beams: {kind: expert, config: {terrains: {beams: 1.0}}}
  expert_stepping_stones: {kind: expert, config: {terrains: {stepping_stones: 1.0}}}

  distill:
    kind: distill
    inputs:
      experts: ["${expert_walk}", "${expert_climb}", "${expert_climb_down}", "${expert_jump}", "${expert_tables}",
                "${expert_rock_pile}", "${expert_low_wall}", "${expert_beams}", "${expert_stepping_stones}"]
    config:
      terrains: {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                 beams: 1.0, stepping_stones: 1.0}
      num_envs: 64
      iterations: 20
      action_noise_std: 0.2

  finetune:
    kind: finetune
    inputs: {start: "${distill}"}
    config:
      terrains: {walk: 0.07, climb: 0.07, climb_down: 0.07, jump: 0.07, tables: 0.07, rock_pile: 0.07,
                 low_wall: 0.07, beams: 0.07, stepping_stones: 0.07, parkour_line: 0.15, scan: 0.11, rubble: 0.11}
      num_envs: 64
      critic_warmup_iterations: 3
      iterations: 10
      learning_rate: 1.0e-4
      init_std: 0.3

  evaluate:
    kind: evaluate
    inputs:
      policies: ["${expert_walk}", "${expert_climb}", "${expert_climb_down}", "${expert_jump}", "${expert_tables}",
                 "${expert_rock_pile}", "${expert_low_wall}", "${expert_beams}", "${expert_stepping_stones}",
                 "${distill}", "${finetune}"]
    config:
      terrains: [walk, climb, climb_down, jump, tables, rock_pile, low_wall, beams, stepping_stones, parkour_line, scan,
                 rubble, arranged_rocks, gap_climb, climb_down_stones]
      difficulty: 0.3  # tiny budgets: at the paper's 0.9 every rate would read 0
      episodes: 8  # the fewest for a readable rate; untrained policies run every episode to its time limit
      num_envs: 8  # per policy, one episode each: the 9 experts share one 72-env simulation per terrain, students 16
      workers: 2  # a terrain's expert and student simulations run side by side on the two cores
