"""`parkour bench train`: the expert config it times — a stage config file, an expert stage of a pipeline, or the
defaults — with the command line's overrides, timed by the expert kind's own benchmark (stages/expert/bench.py)."""

from __future__ import annotations

import contextlib
import sys
import tempfile
from pathlib import Path
from typing import Any

from orchestrator.bench import BadOption, BenchError


def expert_config(config: str | None, stage: str | None):
    """The ExpertConfig of `config` (a stage config YAML, or with `stage` a pipeline YAML); the defaults without."""
    from orchestrator.errors import PipelineError
    from stages.expert.config import ExpertConfig

    if config is None:
        return ExpertConfig()
    if stage is not None:
        from orchestrator.loader import load_pipeline

        pipeline = load_pipeline(config)
        if stage not in pipeline.stages or pipeline.stages[stage].kind != "expert":
            experts = [s for s, st in pipeline.stages.items() if st.kind == "expert"]
            raise PipelineError(f"--stage {stage!r} is not an expert stage here; expert stages: {experts}", config)
        return pipeline.stages[stage].config
    from orchestrator.standalone import standalone_pipeline

    return next(iter(standalone_pipeline("expert", Path(config)).stages.values())).config


def with_overrides(cfg, num_envs: int | None, sim: dict[str, Any], ppo: dict[str, Any]):
    """`cfg` with the flags that were given (None: not given): num_envs, env fields and PPO fields. A bad backend
    name is a BenchError, a PPO value its model refuses a BadOption naming the field's own message."""
    from sim.backend import BackendError, resolve_backend

    if num_envs:
        cfg = cfg.model_copy(update={"num_envs": num_envs})
    sim = {k: v for k, v in sim.items() if v is not None}
    if sim:
        cfg = cfg.model_copy(update={"env": cfg.env.with_values(**sim)})
    try:  # bad names fail before the world is built
        resolve_backend(cfg.env.backend, cfg.env.device, say=lambda _: None)
    except BackendError as e:
        raise BenchError(str(e)) from None
    ppo = {k: v for k, v in ppo.items() if v is not None}
    if ppo:
        try:
            cfg = cfg.model_copy(update={"ppo": type(cfg.ppo)(**{**cfg.ppo.model_dump(), **ppo})})
        except ValueError as e:  # pydantic's: the field's own message
            raise BadOption(e.errors()[0]["msg"] if hasattr(e, "errors") else str(e)) from None
    return cfg


def bench_train(config: str | None, stage: str | None, *, num_envs: int | None, iterations: int, threads: int,
                sim: dict[str, Any], ppo: dict[str, Any]) -> dict:
    """Collection, whole-iteration and bare-physics steps/s of the config's expert training, in a scratch work
    directory; rsl_rl's model printout goes to stderr, so stdout holds the result alone."""
    from orchestrator.context import WorkerContext
    from orchestrator.errors import PipelineError
    from sim.backend import BackendError
    from stages.expert.bench import bench_train as run_train

    try:
        cfg = expert_config(config, stage)
    except (PipelineError, ValueError) as e:
        raise BenchError(str(e)) from None
    cfg = with_overrides(cfg, num_envs, sim, ppo)
    with tempfile.TemporaryDirectory(prefix="parkour-bench-") as wd, contextlib.redirect_stdout(sys.stderr):
        try:
            return run_train(cfg, WorkerContext(Path(wd), {}, threads), iterations=iterations)
        except BackendError as e:  # the gpu extra missing, no GPU, Warp's buffers overflowing
            raise BenchError(str(e)) from None
