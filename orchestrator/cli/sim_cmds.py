"""`parkour sim …`: depth-camera demo picture, depth benchmark (sim/bench_depth.py), backend comparison. Heavy
imports live inside the commands."""

from __future__ import annotations

from typing import Optional

import typer

app = typer.Typer(no_args_is_help=True)

BASE_HEIGHT = 0.55  # m above the spawn point: ANYmal D standing


def register_top_level(root: typer.Typer) -> None:
    """No top-level commands from this sub-app."""


def _tile(terrain: str, difficulty: float, rng):
    """A catalogue tile; bad names, specs or meshes end the command with one line naming the problem."""
    from terrains.catalogue import generate

    try:
        return generate(terrain, difficulty, rng)
    except ValueError as err:  # unknown terrain (the message lists the available ones), bad spec, bad mesh
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None


def save_demo_figure(steps: dict, camera_names: list[str], out: str, title: str, max_depth: float) -> None:
    """One row per camera, one column per processing step (raw first); empty/no-hit pixels drawn at max depth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = list(steps)
    rows, cols = len(camera_names), len(names)
    fig, axes = plt.subplots(rows, cols, figsize=(1.9 * cols + 1.0, 1.35 * rows + 0.5), squeeze=False,
                             layout="constrained")
    im = None
    for c, cam in enumerate(camera_names):
        for s, step in enumerate(names):
            img = np.nan_to_num(steps[step][0, c], posinf=max_depth)
            ax = axes[c, s]
            im = ax.imshow(np.minimum(img, max_depth), cmap="viridis", vmin=0.0, vmax=max_depth)
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_title(step, fontsize=9)
            if s == 0:
                ax.set_ylabel(cam, fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.colorbar(im, ax=axes, shrink=0.9, label="depth [m]")
    fig.savefig(out, dpi=110)
    plt.close(fig)


@app.command("depth-demo")
def depth_demo(terrain: str = typer.Option(..., "--terrain", help="Catalogue terrain name."),
               difficulty: float = typer.Option(0.5, "--difficulty", min=0.0, max=1.0),
               seed: int = typer.Option(0, "--seed"),
               x: Optional[float] = typer.Option(None, "--x", help="Tile x of the base (m), on the first spawn's "
                                                 "lane; default: the spawn (the course starts 0.75 m ahead)."),
               out: str = typer.Option(..., "--out", help="PNG file to write.")) -> None:
    """Render the four depth cameras at the tile's first spawn (or at --x on its lane, facing +x): raw, then after
    each noise-model step."""
    import numpy as np

    from sim.math import yaw_quat
    from sim.robot import anymal_d
    from sim.sensors.depth import DepthCameras
    from sim.sensors.noise import DepthNoiseConfig, DepthNoiseModel
    from sim.sensors.raycast import RayCaster
    from terrains.mesh import surface_at, tile_mesh

    tile = _tile(terrain, difficulty, np.random.default_rng(seed))
    caster = RayCaster(tile_mesh(tile))
    spawn = tile.spawns[0]
    pos = np.array([spawn.position]) + np.array([0.0, 0.0, BASE_HEIGHT])
    yaw = spawn.yaw
    if x is not None:
        xy = np.array([[x, spawn.position[1]]])
        pos = np.c_[xy, surface_at(tile.heights, tile.boxes, xy, tile.size, tile.resolution) + BASE_HEIGHT]
        yaw = 0.0
    quat = yaw_quat(np.array([yaw]))
    cams = DepthCameras(caster, anymal_d().cameras)  # the mounts training renders (the robot spec)
    cfg = DepthNoiseConfig()
    noise = DepthNoiseModel(cfg, 1, cams.num_cams, np.random.default_rng(seed))
    steps = noise.steps(cams.render(pos, quat))
    save_demo_figure(steps, [m.name for m in cams.mounts], out,
                     f"{terrain} @ difficulty {difficulty:g}, seed {seed}" + (f", base at x {x:g} m" if x is not None
                                                                               else ""), cfg.max_depth)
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
