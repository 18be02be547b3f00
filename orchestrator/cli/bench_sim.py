"""`parkour bench env`: env throughput against bare physics of the same world (design §4 targets)."""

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
