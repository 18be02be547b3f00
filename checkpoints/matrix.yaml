# The current success-rate matrices (`make results` -> docs/results.md): which committed checkpoints are their
# columns, on which terrains, with how many roll-outs, and at which difficulty under each protocol.
episodes: 24  # roll-outs a cell (the paper: 1000); each matrix runs in 12-17 minutes on 2 cores
protocols:
  # Each expert terrain at the top of the range where its committed expert reaches >= 80 % in the experts' own
  # 128-roll-out evaluation (docs/results.md, "The nine experts"; tests/test_results_doc.py holds the two equal), so
  # a student's cell reads against an expert that has the skill there. The other rows at their easiest (0).
  working:
    title: Each terrain at its working difficulty (where the laptop expert has the skill)
    difficulty: 0.0
    terrain_difficulty: {walk: 0.15, climb: 0.1, climb_down: 0.1, jump: 0.1, tables: 0.25, rock_pile: 0.0,
                         low_wall: 0.05, beams: 0.2, stepping_stones: 0.0}
  # The paper's Table 3 judges every terrain at 90 % of its maximum training difficulty; the laptop-scale policies
  # trained the obstacle terrains on narrower ranges (their lineage.json: env.difficulty_ranges), so each terrain is
  # judged at 90 % of the top of the widest range a committed policy trained it on, and a terrain no committed policy
  # trained on at 90 % of the laptop obstacle range [0, 0.3].
  paper:
    title: The paper's protocol (90 % of the training range)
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
  foundation: [lt_distill_walk, lt_distill6_det, lt_foundation9]
  finetuned: [lt_finetune_std10]
