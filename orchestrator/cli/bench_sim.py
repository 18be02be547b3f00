"""`parkour bench env` (env throughput against bare physics of the same world, design §4 targets) and
`parkour bench train` (a PPO iteration against collection alone)."""

import json

import typer


def register(app: typer.Typer) -> None:
    @app.command("env")
    def bench_env_cmd(
        num_envs: int = typer.Option(256, "--num-envs", help="parallel robots"),
        obs: str = typer.Option("expert", "--obs", help="expert (elevation maps) or student (depth images)"),
        steps: int = typer.Option(100, "--steps", help="policy steps to time"),
        num_rows: int = typer.Option(5, "--num-rows", help="difficulty rows of the benchmark world"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON line"),
    ) -> None:
        """Env steps/s vs bare `Batch.step` of the same world; targets: expert ratio >= 0.8, student >= 0.5x that."""
        from sim.bench import OBS_SETS, bench_env

        if obs not in OBS_SETS:
            raise typer.BadParameter(f"--obs must be one of {sorted(OBS_SETS)}, got {obs!r}")
        result = bench_env(num_envs=num_envs, obs=obs, steps=steps, num_rows=num_rows)
        typer.echo(json.dumps(result) if as_json else "\n".join(f"{k}: {v}" for k, v in result.items()))

    @app.command("train")
    def bench_train_cmd(
        config: str = typer.Option(None, "--config", help="an expert stage config YAML (default: walk, 256 envs)"),
        num_envs: int = typer.Option(None, "--num-envs", help="override the config's num_envs"),
        iterations: int = typer.Option(5, "--iterations", help="PPO iterations to time (after one warm-up)"),
        threads: int = typer.Option(2, "--threads", help="torch threads for the update"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON line"),
    ) -> None:
        """Steps/s of collection and of the whole PPO iteration; target: iteration >= 0.6 x collection."""
        from pathlib import Path

        from orchestrator.errors import PipelineError
        from orchestrator.yamlsrc import load_yaml
        from stages.bench_train import bench_train
        from stages.expert.config import ExpertConfig

        data = {}
        if config:
            doc = load_yaml(Path(config))
            data = doc.data.get("config", doc.data) if isinstance(doc.data, dict) else {}
        if num_envs:
            data = {**data, "num_envs": num_envs}
        try:
            cfg = ExpertConfig(**data)
        except ValueError as e:
            raise PipelineError(f"not an expert config: {str(e).splitlines()[0]}", config or "<defaults>") from None
        result = bench_train(cfg, iterations=iterations, num_threads=threads)
        typer.echo(json.dumps(result) if as_json else "\n".join(f"{k}: {v}" for k, v in result.items()))
