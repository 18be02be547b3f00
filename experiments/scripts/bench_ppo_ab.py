"""PPO iteration vs collection for rsl_rl's PPO, ExpertPPO and ExpertPPO + bf16, in one process (experiments/results-history.md).

usage: python experiments/scripts/bench_ppo_ab.py [ROUNDS] [PIPELINE STAGE]   (default: 2 rounds of experiments/laptop/pipeline.yaml
expert_climb, 10 iterations each after a warm-up); one JSON line per variant and round
"""
import contextlib
import json
import sys
import tempfile
from pathlib import Path

import stages.rl_config as rl_config
from orchestrator.bench.train import expert_config
from orchestrator.context import WorkerContext
from stages.expert.bench import bench_train

rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 2
pipeline, stage = sys.argv[2:4] if len(sys.argv) > 3 else ("experiments/laptop/pipeline.yaml", "expert_climb")
cfg = expert_config(pipeline, stage)
variants = [("rsl_rl", "rsl_rl.algorithms:PPO", False), ("expert_ppo", "stages.ppo:ExpertPPO", False),
            ("expert_ppo_bf16", "stages.ppo:ExpertPPO", True)]
for _ in range(rounds):
    for name, algorithm, bf16 in variants:
        rl_config.PPO_CLASS = algorithm  # read when expert_ppo_cfg builds the runner config
        c = cfg.model_copy(update={"ppo": cfg.ppo.model_copy(update={"mixed_precision": bf16})})
        with tempfile.TemporaryDirectory(prefix="parkour-bench-") as wd, contextlib.redirect_stdout(sys.stderr):
            r = bench_train(c, WorkerContext(Path(wd), {}, 2), iterations=10)
        print(json.dumps({"variant": name, **{k: r[k] for k in ("collect_steps_per_s", "iteration_steps_per_s",
                                                                 "ratio", "update_s")}}), flush=True)
