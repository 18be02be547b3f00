# Session 14 of issue 5: why the depth student does not jump. Every student so far (sessions 5-13) got 0-3 % on
# jump while it walked and climbed, also with 2-4x the jump share, without the depth noise, with longer BPTT windows;
# session 13's video shows it walking up to the 0.19 m gap like the expert and then stepping into it. Here students
# distil the jump expert alone, from scratch (session 7's recipe: half of the envs acting with the mean), so nothing
# else competes: with depth (and longer, clean, with a decoder that rebuilds the map, with the front-lower camera
# re-aimed), and with the expert's elevation map instead of depth (in memory and head, in memory only).
# Results in experiments/results-history.md ("Session 14").
name: laptop_s14
name_prefix: lt_
executor: local
include: ../../pipelines/profiles/laptop.yaml  # the committed checkpoints' robot: joint PD 150 / 4, terminations

defaults:
  distill:
    num_envs: 128
    action_noise_std: 0.2
    checkpoint_every: 25
    iterations: 400
    deterministic_fraction: 0.5
    distill: {learning_rate: 5.0e-4}
    env: &env
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2], parkour_line: [0.0, 0.3]}
  evaluate:
    terrain_difficulty: {jump: 0.1}
    episodes: 128
    num_envs: 128

stages:
  jump6_start: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  distill_jump:  # the depth student, the jump expert alone
    kind: distill
    threads: 1
    inputs: {experts: ["${jump6_start}"]}
    config: {terrains: {jump: 1.0}}
  distill_jump_elevation:  # the same DAgger and memory, reading the expert's elevation map instead of depth
    kind: distill
    threads: 1
    inputs: {experts: ["${jump6_start}"]}
    config:
      terrains: {jump: 1.0}
      student: {perception: elevation, memory_obs: [proprio, elevation_fine]}
  distill_jump_elevation_memory:  # the map only through the memory (the head reads proprio and command), as depth
    kind: distill
    threads: 1
    inputs: {experts: ["${jump6_start}"]}
    config:
      terrains: {jump: 1.0}
      student: {perception: elevation, memory_obs: [proprio, elevation_fine], head_obs: [proprio, command]}
  distill_jump_clean:  # the depth student without the noise model's edge noise, holes and blind spot (clip, blur on)
    kind: distill
    threads: 1
    inputs: {experts: ["${jump6_start}"]}
    config:
      terrains: {jump: 1.0}
      env: {depth_noise: {edge_noise: false, holes: false, blind_spot: false}}
  distill_jump_more:  # does the depth student only need longer? 400 iterations more of distill_jump
    kind: distill
    threads: 1
    inputs: {experts: ["${jump6_start}"], start: "${distill_jump}"}
    config: {terrains: {jump: 1.0}}
  distill_jump_belief:  # the depth student with a decoder that reconstructs the expert's map from its memory
    kind: distill
    threads: 1
    inputs: {experts: ["${jump6_start}"]}
    config:
      terrains: {jump: 1.0}
      student: {reconstruct: elevation_fine}
      distill: {reconstruction_coef: 1.0}
  distill_jump_belief10:  # the decoder's loss at 10x: the map has to be held, gap and all
    kind: distill
    threads: 1
    inputs: {experts: ["${jump6_start}"]}
    config:
      terrains: {jump: 1.0}
      student: {reconstruct: elevation_fine}
      distill: {reconstruction_coef: 10.0}
  distill_jump_pitch80:  # the jump expert walks nose-up ~20 deg: the front-lower camera pitched 80 instead of 60 deg
    kind: distill
    threads: 1
    inputs: {experts: ["${jump6_start}"]}
    config:
      terrains: {jump: 1.0}
      env: {camera_pitch_deg: {front_lower: 80.0}}
  distill6_det_start: {kind: import, config: {path: ../../checkpoints/lt_distill6_det}}
  # jump at 0.1 and 0 (0.19 / 0.10 m gaps), in the evaluation's default depth noise; the three-expert student
  # (session 7) for reference
  evaluate_jump:
    kind: evaluate
    inputs:
      policies: ["${jump6_start}", "${distill6_det_start}", "${distill_jump}", "${distill_jump_more}",
                 "${distill_jump_clean}", "${distill_jump_belief}", "${distill_jump_elevation}",
                 "${distill_jump_elevation_memory}"]
    config: {terrains: [jump], terrain_difficulty: {jump: 0.1}}
  evaluate_jump0:
    kind: evaluate
    inputs:
      policies: ["${jump6_start}", "${distill6_det_start}", "${distill_jump}", "${distill_jump_more}",
                 "${distill_jump_clean}", "${distill_jump_belief}", "${distill_jump_elevation}",
                 "${distill_jump_elevation_memory}"]
    config: {terrains: [jump], terrain_difficulty: {jump: 0.0}}
  # the two later arms, each in its own matrix (a student's camera aim is its sensor: evaluated with it)
  evaluate_pitch80:
    kind: evaluate
    inputs: {policies: ["${distill_jump_pitch80}"]}
    config: {terrains: [jump], terrain_difficulty: {jump: 0.1}, env: {camera_pitch_deg: {front_lower: 80.0}}}
  evaluate_pitch80_0:
    kind: evaluate
    inputs: {policies: ["${distill_jump_pitch80}"]}
    config: {terrains: [jump], terrain_difficulty: {jump: 0.0}, env: {camera_pitch_deg: {front_lower: 80.0}}}
  evaluate_belief10:
    kind: evaluate
    inputs: {policies: ["${distill_jump_belief10}"]}
    config: {terrains: [jump], terrain_difficulty: {jump: 0.1}}
  evaluate_belief10_0:
    kind: evaluate
    inputs: {policies: ["${distill_jump_belief10}"]}
    config: {terrains: [jump], terrain_difficulty: {jump: 0.0}}
