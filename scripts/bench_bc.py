"""Behaviour cloning on a recorded dataset against DAgger: student optimizer steps per second (one JSON object).

usage: OMP_WAIT_POLICY=PASSIVE python scripts/bench_bc.py [--num-envs 64] [--threads 2] [--epochs 2] [--iterations 2]
Records `--sequences` 24-step sequences per env with two committed experts (walk, climb; the laptop robot of
pipelines/profiles/laptop.yaml), then runs a distillation of the default student that first takes `--epochs` epochs
of behaviour cloning on it (64 sequences a batch) and then `--iterations` DAgger iterations at the default settings
(24 steps, 4 epochs of 8-step windows: 12 optimizer steps an iteration, as a BC epoch of 256 sequences has).
"""
import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from orchestrator.context import WorkerContext  # noqa: E402
from stages.base import InputArtifact  # noqa: E402
from stages.distill.config import DistillConfig  # noqa: E402
from stages.distill.stage import DistillStage  # noqa: E402
from stages.models_io import load_checkpoint  # noqa: E402
from stages.record.config import RecordConfig  # noqa: E402
from stages.record.stage import RecordStage  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--num-envs", type=int, default=64)
p.add_argument("--threads", type=int, default=2)
p.add_argument("--sequences", type=int, default=4, help="sequences per env recorded")
p.add_argument("--epochs", type=int, default=2)
p.add_argument("--iterations", type=int, default=2)
a = p.parse_args()

robot = yaml.safe_load((ROOT / "pipelines/profiles/laptop.yaml").read_text())["defaults"]["distill"]["env"]
env = {**robot, "num_rows": 5}
ck = ROOT / "checkpoints"
experts = [InputArtifact("walk", 1, "expert", ck / "lt_expert_walk_window_fixed", ("walk",)),
           InputArtifact("climb", 1, "expert", ck / "lt_expert_climb", ("climb",))]
with tempfile.TemporaryDirectory() as tmp:
    t0 = time.perf_counter()
    rec = RecordStage(RecordConfig(num_envs=a.num_envs, sequence_length=24, sequences_per_env=a.sequences,
                                   env=env)).run(WorkerContext(Path(tmp) / "rec", {"experts": experts}, a.threads))
    record_s = time.perf_counter() - t0  # env build included
    dataset = InputArtifact("rec", 1, "dataset", rec.path, rec.terrains)
    cfg = DistillConfig(num_envs=a.num_envs, iterations=a.iterations, env=env, bc_epochs=a.epochs,
                        bc_batch_sequences=64)
    out = DistillStage(cfg).run(WorkerContext(Path(tmp) / "distill", {"experts": experts, "dataset": dataset},
                                              a.threads))
    curves = load_checkpoint(out.path / "policy.pt")["infos"]["curves"]
s = cfg.distill
per_iteration = s.num_learning_epochs * s.num_steps_per_env // s.gradient_length
bc = [r["updates_per_s"] for r in curves if r["phase"] == "bc"]
dagger = [r["steps_per_s"] * per_iteration / (a.num_envs * s.num_steps_per_env) for r in curves
          if r["phase"] == "distill"]
print(json.dumps({"record_steps_per_s": rec.metrics["steps"] / record_s,
                  "bc_optimizer_steps_per_s": bc, "dagger_optimizer_steps_per_s": dagger,
                  "bc_over_dagger": (sum(bc) / len(bc)) / (sum(dagger) / len(dagger)),
                  "bc_loss": [curves[0].get("bc_loss_start"), out.metrics.get("bc_imitation_loss")],
                  "num_envs": a.num_envs, "threads": a.threads, "dataset_steps": rec.metrics["steps"]}, indent=1))
