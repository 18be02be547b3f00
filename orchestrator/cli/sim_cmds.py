"""`parkour sim …`: depth-camera demo picture (sim/depth_demo.py), depth benchmark (sim/bench_depth.py),
backend comparison (sim/backend_compare.py). Heavy imports live inside the commands."""

from __future__ import annotations

from typing import Optional

import typer

app = typer.Typer(no_args_is_help=True)


def register_top_level(root: typer.Typer) -> None:
    """No top-level commands from this sub-app."""


@app.command("depth-demo")
def depth_demo(terrain: str = typer.Option(..., "--terrain", help="Catalogue terrain name."),
               difficulty: float = typer.Option(0.5, "--difficulty", min=0.0, max=1.0),
               seed: int = typer.Option(0, "--seed"),
               x: Optional[float] = typer.Option(None, "--x", help="Tile x of the base (m), on the first spawn's "
                                                 "lane; default: the spawn (the course starts 0.75 m ahead)."),
               out: str = typer.Option(..., "--out", help="PNG file to write.")) -> None:
    """Render the four depth cameras at the tile's first spawn (or at --x on its lane, facing +x): raw, then after
    each noise-model step."""
    from sim.depth_demo import demo_steps, save_demo_figure

    try:
        steps, cameras, max_depth = demo_steps(terrain, difficulty, seed, x)
    except ValueError as err:  # unknown terrain (the message lists the available ones), bad spec, bad mesh
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    save_demo_figure(steps, cameras, out, f"{terrain} @ difficulty {difficulty:g}, seed {seed}"
                     + (f", base at x {x:g} m" if x is not None else ""), max_depth)
    typer.echo(out)


@app.command("depth-bench")
def depth_bench(terrain: str = typer.Option("walk", "--terrain"),
                difficulty: float = typer.Option(0.5, "--difficulty", min=0.0, max=1.0),
                num_envs: list[int] = typer.Option([64, 256], "--num-envs"),
                threads: int = typer.Option(2, "--threads", min=1),
                repeats: int = typer.Option(5, "--repeats", min=1),
                seed: int = typer.Option(0, "--seed")) -> None:
    """Print one JSON line per env count: ray-cast depth render and noise-model cost for all 4 cameras (ms)."""
    import json

    from sim.bench_depth import bench_depth

    try:
        rows = bench_depth(terrain, difficulty, num_envs, threads, repeats, seed)
    except ValueError as err:  # unknown terrain (the message lists the available ones), bad spec, bad mesh
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    for row in rows:
        typer.echo(json.dumps(row))


@app.command("compare-backends")
def compare_backends_cmd(num_envs: int = typer.Option(4, "--num-envs", min=1),
                         steps: int = typer.Option(50, "--steps", min=1, help="policy steps (half standing)"),
                         seed: int = typer.Option(0, "--seed"),
                         terrain: str = typer.Option("walk", "--terrain"),
                         difficulty: float = typer.Option(0.5, "--difficulty", min=0.0, max=1.0),
                         device: str = typer.Option("cpu", "--device", help="Warp's device: cpu or cuda"),
                         as_json: bool = typer.Option(False, "--json", help="print one JSON line")) -> None:
    """Same start, randomisation and actions on mujoco.batch and MuJoCo Warp; Embree against Warp's BVH rays."""
    import json

    from pydantic import ValidationError

    from sim.backend import BackendError
    from sim.backend_compare import compare_backends

    try:
        result = compare_backends(num_envs=num_envs, steps=steps, seed=seed, terrain=terrain, difficulty=difficulty,
                                  device=device)
    except ValidationError as err:  # the world's config: an unknown terrain
        typer.echo(f"error: --terrain: {err.errors()[0]['msg']}", err=True)
        raise typer.Exit(1) from None
    except (BackendError, ValueError) as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    typer.echo(json.dumps(result) if as_json else "\n".join(f"{k}: {v}" for k, v in result.items()))
