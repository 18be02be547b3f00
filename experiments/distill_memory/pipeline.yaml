# The depth student's memory and the jump. Its truncated-BPTT window is 8 policy steps (0.16 s) inside 24-step
# roll-outs, while the gap leaves the depth cameras' view 0.3-1 s before the legs cross it: the gradient never
# reaches the frames that saw the gap. From scratch, a student takes ~1000 DAgger iterations (lt_distill6, over an
# hour alone on a core) and three arms side by side ran at 150-170 steps/s each here: ~6 h. So the arms go on from
# the committed student (lt_distill6_det: walk, climb, jump6; 8-step windows; it walks and climbs, it does not
# jump), on its own mix and settings, the same samples each: 8-step windows (the control: more of the same); the
# whole 24-step roll-out as one window; 48-step roll-outs, each one window (half the iterations). Every arm runs 4
# epochs, so each sample is seen as often; the longer windows take fewer, larger optimizer steps. Each stage in a
# process of its own:
#   PARKOUR_HOME=/tmp/memory parkour pipeline run experiments/distill_memory/pipeline.yaml --stage NAME
# then the evaluation (jump at 0.1 / 0.2, walk at 0.3, climb at 0.1; 64 roll-outs a cell):
#   PARKOUR_HOME=/tmp/memory parkour pipeline run experiments/distill_memory/pipeline.yaml
# (The run of 2026-12-21 was evaluated with `parkour evaluate` on the packed students instead: the code changed
# between its distillations and its evaluation, so the pipeline would have distilled again. Results in
# docs/results.md, "The depth student's memory and the jump".)
name: distill_memory
name_prefix: lt_
executor: {kind: local, threads: 1}
include: ../../pipelines/profiles/laptop.yaml

defaults:
  distill:
    terrains: {walk: 1.0, climb: 1.0, jump: 1.0}
    num_envs: 128
    iterations: 150
    action_noise_std: 0.2
    deterministic_fraction: 0.5
    checkpoint_every: 25
    distill: {learning_rate: 5.0e-4}
    env:
      num_rows: 10
      difficulty_ranges: {climb: [0.0, 0.3], jump: [0.0, 0.2]}
  evaluate:
    episodes: 64
    num_envs: 64

stages:
  walk_start: {kind: import, config: {path: ../../checkpoints/lt_expert_walk_tuned}}
  climb_start: {kind: import, config: {path: ../../checkpoints/lt_expert_climb}}
  jump_start: {kind: import, config: {path: ../../checkpoints/lt_expert_jump6}}
  student_start: {kind: import, config: {path: ../../checkpoints/lt_distill6_det}}

  distill_window8:
    kind: distill
    inputs: &teach {experts: ["${walk_start}", "${climb_start}", "${jump_start}"], start: "${student_start}"}
  distill_window24:
    kind: distill
    inputs: *teach
    config: {distill: {learning_rate: 5.0e-4, gradient_length: 24}}
  distill_window48:
    kind: distill
    inputs: *teach
    config: {iterations: 75, distill: {learning_rate: 5.0e-4, num_steps_per_env: 48, gradient_length: 48}}

  evaluate_jump:
    kind: evaluate
    inputs: &students {policies: ["${jump_start}", "${student_start}", "${distill_window8}", "${distill_window24}",
                                  "${distill_window48}"]}
    config: {terrains: [jump], difficulty: 0.1}
  evaluate_jump_hard:
    kind: evaluate
    inputs: *students
    config: {terrains: [jump], difficulty: 0.2}
  evaluate_rest:
    kind: evaluate
    inputs: {policies: ["${walk_start}", "${climb_start}", "${student_start}", "${distill_window8}",
                        "${distill_window24}", "${distill_window48}"]}
    config: {terrains: [walk, climb], difficulty: 0.3, terrain_difficulty: {climb: 0.1}}
