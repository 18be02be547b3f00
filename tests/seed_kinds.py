"""Tiny stage kinds for the seed, sweep and comparison tests (no tests here): a 'training' whose policy succeeds with a
seeded rate, and an 'evaluation' that draws each cell's roll-outs from it and writes the real matrix.json layout.

Importable by spawned workers and Ray workers (tests/ on their path), like test_pipeline_kinds.
"""

from __future__ import annotations

import json
import os
import time
from typing import ClassVar

import numpy as np
from pydantic import Field

from stages.base import Stage, StageConfig, StageOutput, register_stage_kind


class SeededConfig(StageConfig):
    """A policy of success rate `rate` + `spread` × a normal draw seeded by `seed`."""

    INPUTS: ClassVar[dict[str, str] | None] = {"init_from": "optional"}

    rate: float = Field(0.5, ge=0, le=1, description="mean success rate over seeds")
    spread: float = Field(0.0, ge=0, description="seed-to-seed standard deviation of the rate")
    learning_rate: float = Field(1e-3, gt=0, description="only named (a sweep's field)")
    fail_seeds: list[int] = Field(default_factory=list, description="seeds that raise")
    sleep: float = Field(0.0, ge=0, description="seconds the stage takes")


class SeededStage(Stage):
    kind = "t_seeded"
    Config = SeededConfig

    def run(self, ctx) -> StageOutput:
        cfg = self.config
        if cfg.seed in cfg.fail_seeds:
            raise RuntimeError(f"planned failure of seed {cfg.seed}")
        started = time.time()
        time.sleep(cfg.sleep)
        rng = np.random.default_rng(cfg.seed)
        rate = float(np.clip(cfg.rate + cfg.spread * rng.standard_normal(), 0.0, 1.0))
        (ctx.output_dir / "policy.json").write_text(json.dumps({"rate": rate, "seed": cfg.seed}))
        node = ""
        try:
            import ray

            if ray.is_initialized():
                node = ray.get_runtime_context().get_node_id()
        except ImportError:
            pass
        return StageOutput(kind="expert", path=ctx.output_dir, terrains=("walk",), metrics={"rate": rate},
                           metadata={"node": node, "pid": os.getpid(), "started": started, "ended": time.time()})


class RolloutsConfig(StageConfig):
    INPUTS: ClassVar[dict[str, str] | None] = {"policies": "many"}

    terrains: list[str] = Field(default_factory=lambda: ["walk"], description="cells per policy")
    episodes: int = Field(20, ge=1, description="roll-outs a cell")
    offsets: dict[str, float] = Field(default_factory=dict, description="terrain -> added to every rate")


class RolloutsStage(Stage):
    """Each cell's successes ~ Binomial(episodes, the policy's rate), seeded by the policy's seed and the terrain."""

    kind = "t_rollouts"
    Config = RolloutsConfig

    def run(self, ctx) -> StageOutput:
        cfg = self.config
        cells, labels = [], {}
        for p in ctx.inputs["policies"]:
            pol = json.loads((p.path / "policy.json").read_text())
            labels[p.name] = p.ref
            for i, t in enumerate(cfg.terrains):
                rng = np.random.default_rng([cfg.seed, pol["seed"], i, int(pol["rate"] * 1e6)])
                rate = float(np.clip(pol["rate"] + cfg.offsets.get(t, 0.0), 0.0, 1.0))
                k = int(rng.binomial(cfg.episodes, rate))
                cells.append({"policy": p.name, "terrain": t, "success_rate": k / cfg.episodes,
                              "episodes": cfg.episodes})
        (ctx.output_dir / "matrix.json").write_text(json.dumps(cells, indent=1))
        (ctx.output_dir / "config.json").write_text(json.dumps({"stage": cfg.model_dump(mode="json"),
                                                                "policies": labels}))
        return StageOutput(kind="evaluation", path=ctx.output_dir, terrains=tuple(cfg.terrains),
                           metadata={"labels": labels})


for _cls in (SeededStage, RolloutsStage):
    register_stage_kind(_cls.kind, _cls, _cls.Config)
