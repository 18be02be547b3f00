"""Small stage kinds that do real work (files, checkpoints, sleeps) for the orchestrator tests; no tests here.

They live in an importable module so spawned workers, Ray workers and `parkour` subprocesses (through
`PARKOUR_PLUGINS=test_pipeline_kinds`) load the same classes.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import ClassVar

from pydantic import Field

from stages.base import Stage, StageConfig, StageOutput, register_stage_kind


class CountConfig(StageConfig):
    """Count `steps` steps, sleeping `sleep` s each, checkpointing every step; `value` shapes the output."""

    INPUTS: ClassVar[dict[str, str] | None] = {"init_from": "optional"}

    steps: int = Field(3, ge=1)
    sleep: float = Field(0.0, ge=0)
    value: float = 1.0
    fail_at: int | None = None  # raise at this step (a failing stage)


class CountStage(Stage):
    kind = "t_expert"
    Config = CountConfig
    out_kind: ClassVar[str] = "expert"

    def combine(self, ctx) -> float:
        init = ctx.inputs.get("init_from")
        return self.config.value + (json.loads((init.path / "policy.json").read_text())["value"] if init else 0.0)

    def run(self, ctx) -> StageOutput:
        ckpt: Path = ctx.checkpoint_path()
        start = json.loads(ckpt.read_text())["step"] if ckpt.exists() else 0
        started = time.time()
        for step in range(start, self.config.steps):
            if self.config.fail_at is not None and step == self.config.fail_at:
                raise RuntimeError(f"planned failure at step {step}")
            time.sleep(self.config.sleep)
            # metrics before the checkpoint, as stages/training.py does: a kill between the two then re-logs a
            # step on resume (the last value wins) instead of losing it
            ctx.log_metrics({"reward": step * self.config.value, "steps_per_s": 1.0}, step=step)
            ctx.progress(step + 1, self.config.steps, reward=step * self.config.value)
            tmp = ckpt.with_suffix(".tmp")  # atomic: a kill mid-write must not leave a torn checkpoint
            tmp.write_text(json.dumps({"step": step + 1}))
            os.replace(tmp, ckpt)
        ctx.log_params({"threads": ctx.num_threads})
        value = self.combine(ctx)
        (ctx.output_dir / "policy.json").write_text(json.dumps({"value": value, "steps": self.config.steps}))
        return StageOutput(kind=self.out_kind, path=ctx.output_dir, terrains=("flat",),
                           metrics={"final_reward": value},
                           metadata={"resumed_from": start, "started": started, "ended": time.time(),
                                     "pid": os.getpid(), "threads": ctx.num_threads})


class MergeConfig(CountConfig):
    INPUTS: ClassVar[dict[str, str] | None] = {"experts": "many"}


class MergeStage(CountStage):
    kind = "t_distill"
    Config = MergeConfig
    out_kind = "foundation"

    def combine(self, ctx) -> float:
        return self.config.value + sum(json.loads((e.path / "policy.json").read_text())["value"]
                                       for e in ctx.inputs["experts"])


class TuneConfig(CountConfig):
    INPUTS: ClassVar[dict[str, str] | None] = {"start": "one"}


class TuneStage(CountStage):
    kind = "t_finetune"
    Config = TuneConfig
    out_kind = "finetuned"

    def combine(self, ctx) -> float:
        return self.config.value + json.loads((ctx.inputs["start"].path / "policy.json").read_text())["value"]


class CopyConfig(CountConfig):
    LIGHT = True  # as the import stage: no share of the threads


class CopyStage(CountStage):
    kind = "t_copy"
    Config = CopyConfig


class ScoreConfig(StageConfig):
    INPUTS: ClassVar[dict[str, str] | None] = {"policies": "many"}


class ScoreStage(Stage):
    """An evaluation: a 'success rate' per policy, attached to each policy's registry entry."""

    kind = "t_eval"
    Config = ScoreConfig

    def run(self, ctx) -> StageOutput:
        rates = {p.ref: min(1.0, json.loads((p.path / "policy.json").read_text())["value"] / 10.0)
                 for p in ctx.inputs["policies"]}
        (ctx.output_dir / "matrix.json").write_text(json.dumps(rates, sort_keys=True))
        return StageOutput(kind="evaluation", path=ctx.output_dir, metrics={"mean_success": sum(rates.values())},
                           metadata={"policy_metrics": {r: {"success_rate": v} for r, v in rates.items()}})


for _cls in (CountStage, MergeStage, TuneStage, ScoreStage, CopyStage):
    register_stage_kind(_cls.kind, _cls, _cls.Config)
