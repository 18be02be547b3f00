# full.yaml extended by the paper's repeated fine-tuning experiment: the fine-tuned policy is fine-tuned again on
# "climb down on stones" (an unseen terrain no policy solved), with all previous terrains kept and the new one at 3 %
# of the samples; then the policies before and after are evaluated on every terrain (Table 3's last column).
# The two stages at the end are what `parkour add-terrain NAME --mesh FILE --pipeline pipelines/full.yaml` appends for
# a new terrain (climb_down_stones is built in, so here no mesh is needed). Every other stage has full.yaml's content
# key, so after full.yaml has run only these two stages train:
#   finetune_climb_down_stones  4096 x 24 x 1500 = 147 M steps at ~0.65k steps/s  ~ 63 h on 2 cores
#   evaluate_climb_down_stones  2 policies x 16 terrains x 1000 episodes          ~ 1 h
name: down_stones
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

  # repeated fine-tuning on climb_down_stones (parkour add-terrain climb_down_stones --mix 0.03)
  finetune_climb_down_stones:
    kind: finetune
    inputs: {start: '${finetune}'}
    config:
      terrains: {walk: 0.0679, climb: 0.0679, climb_down: 0.0679, jump: 0.0679, tables: 0.0679, rock_pile: 0.0679,
        low_wall: 0.0679, beams: 0.0679, stepping_stones: 0.0679, parkour_line: 0.1455, scan: 0.1067, rubble: 0.1067,
        climb_down_stones: 0.03}
      num_envs: 4096
      critic_warmup_iterations: 100
      iterations: 1500
      learning_rate: 0.0001
      init_std: 0.1
  evaluate_climb_down_stones:
    kind: evaluate
    inputs:
      policies: ['${finetune}', '${finetune_climb_down_stones}']
    config:
      terrains: [walk, climb, climb_down, jump, tables, rock_pile, low_wall, beams, stepping_stones, parkour_line,
        scan, rubble, scan_test, arranged_rocks, gap_climb, climb_down_stones]
      difficulty: 0.9
      episodes: 1000
