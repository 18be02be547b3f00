"""`parkour bench env` (env throughput against bare physics of the same world), `parkour bench
student` (the student's forward pass) and `parkour bench train` (a PPO iteration against collection alone). The
benchmarks live in orchestrator/bench/ and stages/; these commands read flags and print."""

import json

import typer


def _print(result: dict, as_json: bool) -> None:
    typer.echo(json.dumps(result) if as_json else "\n".join(f"{k}: {v}" for k, v in result.items()))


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
    from orchestrator.bench import BadOption, BenchError
    from orchestrator.bench.env import bench_env
    from orchestrator.clitools import fail

    try:
        _print(bench_env(num_envs, obs, steps, num_rows, backend, device), as_json)
    except BadOption as e:
        raise typer.BadParameter(str(e)) from None
    except BenchError as e:
        fail(str(e), e.code)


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
    _print(bench_student(num_envs=num_envs, steps=steps, new_fraction=new_fraction, threads=threads), as_json)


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
    from orchestrator.bench import BadOption, BenchError
    from orchestrator.bench.train import bench_train
    from orchestrator.clitools import fail

    sim = {"backend": backend, "device": device, "leg_capsules": leg_capsules}
    ppo = {"mixed_precision": mixed_precision, "symmetry_fraction": symmetry_fraction,
           "num_learning_epochs": epochs}
    try:
        result = bench_train(config, stage, num_envs=num_envs, iterations=iterations, threads=threads, sim=sim,
                             ppo=ppo)
    except BadOption as e:
        raise typer.BadParameter(str(e)) from None
    except BenchError as e:
        fail(str(e), e.code)
    _print(result, as_json)


def register(app: typer.Typer) -> None:
    app.command("env")(bench_env_cmd)
    app.command("student")(bench_student_cmd)
    app.command("train")(bench_train_cmd)
