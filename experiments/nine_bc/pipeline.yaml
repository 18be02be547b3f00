# "Record once, learn many times" against DAgger alone for the nine-teacher distillation (issue 40's first lever).
# experiments/demo_gain's nine-teacher arm at 1e-3 (40 DAgger iterations, 64 envs, the nine experts, from the
# committed walk student) lost walking (start 65 % -> 38 / 0 %). Here the same arm first behaviour-clones on a
# dataset the nine experts recorded in the student's observations (with the same sigma-0.2 action noise), then runs
# the same 40 DAgger iterations. The dataset holds four times the steps the 40 iterations collect (64 envs x 160
# sequences of 24 steps = 245,760; ~5 min on one core), and BC takes two epochs over it, 64 sequences a batch:
# 2 x 160 batches x 3 windows of 8 steps = 960 optimizer steps, twice DAgger's 40 x 4 epochs x 3 windows = 480. Two
# seeds (the distill stage's seeds 0 and 1, as dg_lr1e3_s0 / _s1), one recording shared by both. The DAgger-alone arm
# (demo_gain's lr1e3_s0 / _s1, same config) runs again here, so both arms have wall times on one machine and one
# evaluation call. Then the start and the four students on demo_gain's evaluation (same terrains, difficulties, 40
# roll-outs a cell, 40 envs). One stage at a time on one thread (the machine's other core is shared):
#   PARKOUR_HOME=/tmp/nine_bc parkour pipeline run experiments/nine_bc/pipeline.yaml
# then: python experiments/nine_bc/table.py /tmp/nine_bc [/tmp/demo_gain, where demo_gain ran]
name: nine_bc
name_prefix: nb_
executor: {kind: local, threads: 1}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  distill:
    env: {num_rows: 5}
  record:
    env: {num_rows: 5}

stages:
  expert_walk: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_window_fixed}}
  expert_climb: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  expert_jump: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  expert_stones: {kind: import, config: {path: ../../checkpoints/lt_expert_stones7}}
  expert_climb_down: {kind: import, config: {path: ../../checkpoints/lt_expert_climb_down11}}
  expert_tables: {kind: import, config: {path: ../../checkpoints/lt_expert_tables2}}
  expert_rock_pile: {kind: import, config: {path: ../../checkpoints/lt_expert_rock_pile9}}
  expert_low_wall: {kind: import, config: {path: ../../checkpoints/lt_expert_low_wall16}}
  expert_beams: {kind: import, config: {path: ../../checkpoints/lt_expert_beams3}}
  walk_student: {kind: import, config: {path: ../../checkpoints/lt_distill_walk}}

  record:
    kind: record
    threads: 1
    inputs:
      experts: &experts ["${expert_walk}", "${expert_climb}", "${expert_climb_down}", "${expert_jump}",
                         "${expert_tables}", "${expert_rock_pile}", "${expert_low_wall}", "${expert_beams}",
                         "${expert_stones}"]
    config:
      terrains: &nine {walk: 1.0, climb: 1.0, climb_down: 1.0, jump: 1.0, tables: 1.0, rock_pile: 1.0, low_wall: 1.0,
                       beams: 1.0, stepping_stones: 1.0}
      num_envs: 64
      sequence_length: 24
      sequences_per_env: 160
      action_noise_std: 0.2

  dagger:  # dagger-s0, dagger-s1: demo_gain's lr1e3_s0 / _s1 again, in this store on this machine (its baseline)
    kind: distill
    seeds: [0, 1]
    threads: 1
    inputs: &inputs
      experts: *experts
      start: "${walk_student}"
    config: &dagger
      terrains: *nine
      num_envs: 64
      iterations: 40
      action_noise_std: 0.2
      deterministic_fraction: 0.5
  bc:  # bc-s0, bc-s1: the same plus the dataset and its behaviour cloning first
    kind: distill
    seeds: [0, 1]
    threads: 1
    inputs: {<<: *inputs, dataset: "${record}"}
    config: {<<: *dagger, bc_epochs: 2, bc_batch_sequences: 64}

  evaluate:
    kind: evaluate
    threads: 1
    inputs:
      policies: ["${walk_student}", "${bc[*]}", "${dagger[*]}"]
    config:
      terrains: [walk, tables, stepping_stones, climb]
      difficulty: 0.3
      terrain_difficulty: {climb: 0.1, stepping_stones: 0.0, tables: 0.15}
      episodes: 40
      num_envs: 40
      max_envs: 40
