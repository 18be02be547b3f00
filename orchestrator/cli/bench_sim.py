"""`parkour bench env` (env throughput against bare physics of the same world), `parkour bench
student` (the student's forward pass) and `parkour bench train` (a PPO iteration against collection alone)."""

import json

import typer


def register(app: typer.Typer) -> None:
    @app.command("env")
    def bench_env_cmd(
        num_envs: int = typer.Option(256, "--num-envs", help="parallel robots"),
        obs: str = typer.Option("expert", "--obs", help="expert (elevation maps), student (depth images) or both "
                                "(the two in alternating rounds: the student-to-expert ratio)"),
        steps: int = typer.Option(100, "--steps", help="policy steps to time"),
        num_rows: int = typer.Option(5, "--num-rows", help="difficulty rows of the benchmark world"),
        backend: str = typer.Option("batch", "--backend", help="batch (mujoco.batch) or warp (MuJoCo Warp)"),
        device: str = typer.Option("cpu", "--device", help="cpu, cuda or auto (warp on a GPU when there is one)"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON line"),
    ) -> None:
        """Env steps/s vs bare physics of the same world; targets: expert ratio >= 0.8, student >= 0.5x that."""
        from orchestrator.clitools import fail
        from sim.backend import BackendError, resolve_backend
        from sim.bench import OBS_SETS, bench_env, bench_pair

        if obs not in (*OBS_SETS, "both"):
            raise typer.BadParameter(f"--obs must be one of {sorted(OBS_SETS) + ['both']}, got {obs!r}")
        sim = {"backend": backend, "device": device}
        try:
            resolve_backend(backend, device, say=lambda _: None)  # bad names fail before the world is built
            result = bench_pair(num_envs=num_envs, steps=steps, num_rows=num_rows, **sim) if obs == "both" else \
                bench_env(num_envs=num_envs, obs=obs, steps=steps, num_rows=num_rows, **sim)
        except BackendError as e:
            fail(str(e))
        typer.echo(json.dumps(result) if as_json else "\n".join(f"{k}: {v}" for k, v in result.items()))

    @app.command("student")
    def bench_student_cmd(
        num_envs: int = typer.Option(256, "--num-envs", help="envs in the batch"),
        steps: int = typer.Option(50, "--steps", help="forward passes to time (after 3 warm-up ones)"),
        new_fraction: float = typer.Option(1 / 3, "--new-fraction", help="share of camera frames new each step"),
        threads: int = typer.Option(1, "--threads", help="torch threads"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON line"),
    ) -> None:
        """The foundation student's forward pass per roll-out step; target: <= 10 ms for 256 envs."""
        from stages.bench_student import bench_student

        if not 0.0 <= new_fraction <= 1.0:
            raise typer.BadParameter(f"--new-fraction must lie in [0, 1], got {new_fraction}")
        result = bench_student(num_envs=num_envs, steps=steps, new_fraction=new_fraction, threads=threads)
        typer.echo(json.dumps(result) if as_json else "\n".join(f"{k}: {v}" for k, v in result.items()))

    @app.command("train")
    def bench_train_cmd(
        config: str = typer.Option(None, "--config",
                                   help="an expert stage config YAML, or a pipeline YAML with --stage"),
        stage: str = typer.Option(None, "--stage", help="the expert stage of the --config pipeline to time"),
        num_envs: int = typer.Option(None, "--num-envs", help="override the config's num_envs"),
        iterations: int = typer.Option(5, "--iterations", help="PPO iterations to time (after one warm-up)"),
        threads: int = typer.Option(2, "--threads", help="threads for the update and (unless env.nthread) physics"),
        mixed_precision: bool = typer.Option(None, "--mixed-precision/--fp32",
                                             help="bf16 or fp32 update (default: ppo.mixed_precision, fp32)"),
        symmetry_fraction: float = typer.Option(None, "--symmetry-fraction",
                                                help="ppo.symmetry_fraction: 1, or a share <= 0.5 mirrored"),
        epochs: int = typer.Option(None, "--epochs", help="ppo.num_learning_epochs (the update's passes)"),
        backend: str = typer.Option(None, "--backend", help="env.backend: batch or warp (default: the config's)"),
        device: str = typer.Option(None, "--device", help="env.device: cpu, cuda or auto (default: the config's)"),
        leg_capsules: bool = typer.Option(None, "--leg-capsules/--no-leg-capsules",
                                          help="env.leg_capsules (default: the config's); the yardstick keeps them"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON line"),
    ) -> None:
        """Steps/s of collection, of the whole PPO iteration and of bare physics of the same world, in alternating
        rounds (default: walk, 256 envs); targets: iteration >= 0.6 x collection and >= 0.6 x bare physics."""
        import contextlib
        import sys
        import tempfile
        from pathlib import Path

        from orchestrator.clitools import fail
        from orchestrator.context import WorkerContext
        from orchestrator.errors import PipelineError
        from sim.backend import BackendError, resolve_backend
        from stages.expert.bench import bench_train

        try:
            cfg = _expert_config(config, stage)
        except (PipelineError, ValueError) as e:
            fail(str(e))
        if num_envs:
            cfg = cfg.model_copy(update={"num_envs": num_envs})
        sim = {k: v for k, v in (("backend", backend), ("device", device), ("leg_capsules", leg_capsules))
               if v is not None}
        if sim:
            cfg = cfg.model_copy(update={"env": {**cfg.env, **sim}})
        try:  # bad names fail before the world is built
            resolve_backend(cfg.env.get("backend", "batch"), cfg.env.get("device", "cpu"), say=lambda _: None)
        except BackendError as e:
            fail(str(e))
        ppo = {k: v for k, v in (("mixed_precision", mixed_precision), ("symmetry_fraction", symmetry_fraction),
                                 ("num_learning_epochs", epochs)) if v is not None}
        if ppo:
            try:
                cfg = cfg.model_copy(update={"ppo": type(cfg.ppo)(**{**cfg.ppo.model_dump(), **ppo})})
            except ValueError as e:  # pydantic's: the field's own message
                raise typer.BadParameter(e.errors()[0]["msg"] if hasattr(e, "errors") else str(e)) from None
        with tempfile.TemporaryDirectory(prefix="parkour-bench-") as wd, \
                contextlib.redirect_stdout(sys.stderr):  # rsl_rl prints its models: keep stdout to the result
            try:
                result = bench_train(cfg, WorkerContext(Path(wd), {}, threads), iterations=iterations)
            except BackendError as e:  # the gpu extra missing, no GPU, Warp's buffers overflowing
                fail(str(e))
        typer.echo(json.dumps(result) if as_json else "\n".join(f"{k}: {v}" for k, v in result.items()))


def _expert_config(config: str | None, stage: str | None):
    from pathlib import Path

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
