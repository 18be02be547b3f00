# pipelines/full.yaml on one CUDA GPU: the same stages, settings and env counts (4096 envs per training stage),
# with `profiles/gpu.yaml` putting the physics on MuJoCo Warp on the GPU (`pip install -e '.[gpu]'`) and the
# policies, rollout storage and PPO / DAgger updates on the same device. Its content keys differ from full.yaml's
# (other floats), so nothing is shared with a CPU run. Stages and their settings must stay those of full.yaml
# (tests/test_pipeline_schema.py checks it).
#
# Wall time: UNMEASURED until a GPU run. Environment steps as in full.yaml: experts 9 x 147 M, distill 98 M,
# finetune 147 M, evaluate ~88 M; each stage takes (its steps) / (its measured env steps/s on the GPU). The rates come
# from `parkour bench train --backend warp --device cuda --num-envs 4096 --json` (experts) and `parkour bench env
# --backend warp --device cuda --num-envs 4096 --obs student --json` (depth students); no GPU rate has been measured
# for this project yet, so none is assumed here. On one GPU the 9 experts run one after another.
# Note: today the env's observations, rewards and resets are numpy on the host (one host copy per step on CUDA).
name: gpu
include: profiles/gpu.yaml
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
