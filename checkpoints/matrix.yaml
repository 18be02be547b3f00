# The current success-rate matrix (`make results` -> docs/results.md): which committed checkpoints are its columns,
# on which terrains and at which difficulty. The paper's Table 3 judges every terrain at 90 % of its maximum
# training difficulty; the laptop-scale policies trained the obstacle terrains on narrower ranges (their lineage.json:
# env.difficulty_ranges), so each terrain is judged at 90 % of the top of the widest range a committed policy trained
# it on, and a terrain no committed policy trained on at 90 % of the laptop obstacle range [0, 0.3].
episodes: 24  # roll-outs a cell (the paper: 1000); the whole matrix runs in 12-17 minutes on 2 cores
difficulty: 0.9
terrain_difficulty:
  climb: 0.27
  climb_down: 0.27
  jump: 0.18
  tables: 0.45
  rock_pile: 0.27
  low_wall: 0.27
  beams: 0.27
  stepping_stones: 0.27
  parkour_line: 0.27
  rubble: 0.27
  arranged_rocks: 0.27
  gap_climb: 0.27
  climb_down_stones: 0.27
# scan_test (unseen: the scan family's held-out meshes) is judged at the difficulty of scan, the family's training part
terrains: [walk, climb, climb_down, jump, tables, rock_pile, low_wall, beams, stepping_stones, parkour_line, scan,
           rubble, scan_test, arranged_rocks, gap_climb, climb_down_stones]
policies:  # column groups in Table 3's order: the nine experts, foundation students, fine-tuned students
  expert: [lt_expert_walk_window_fixed, lt_expert_climb, lt_expert_climb_down11, lt_expert_jump6, lt_expert_tables2,
           lt_expert_rock_pile9, lt_expert_low_wall16, lt_expert_beams3, lt_expert_stones7]
  foundation: [lt_distill_walk, lt_distill6_det]
  finetuned: [lt_finetune_std10]
