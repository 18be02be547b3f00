"""`parkour terrain list|show`: browse the terrain catalogue. Only typer is imported at module level."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(no_args_is_help=True)


@app.command("list")
def list_cmd(as_json: bool = typer.Option(False, "--json", help="Print a JSON list of {name, set, source}.")) -> None:
    """List built-in and user terrains."""
    import json

    from terrains.catalogue import list_terrains

    infos = list_terrains()
    if as_json:
        typer.echo(json.dumps([{"name": i.name, "set": i.set, "source": i.source} for i in infos]))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("name", "set", "source")
    for i in infos:
        table.add_row(i.name, i.set, i.source)
    Console().print(table)


@app.command("show")
def show_cmd(name: str = typer.Argument(..., help="Terrain name (see `parkour terrain list`)."),
             difficulty: float = typer.Option(0.5, "--difficulty", "-d", help="Difficulty in [0, 1]."),
             out: Path = typer.Option(..., "--out", "-o", help="PNG file to write."),
             seed: int = typer.Option(0, "--seed", help="Generator seed.")) -> None:
    """Render a terrain tile: top-view height map (spawns, goals) and a 3-D view."""
    import numpy as np
    from pydantic import ValidationError

    from terrains.catalogue import generate

    try:
        tile = generate(name, difficulty, np.random.default_rng(seed))
    except ValidationError as err:
        raise typer.BadParameter(f"difficulty {difficulty}: {err.errors()[0]['msg']}") from None
    except ValueError as err:  # unknown terrain, bad spec, bad mesh: one line each
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    render_tile(tile, out)
    typer.echo(str(out))


def render_tile(tile, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from terrains.mesh import top_surface

    top = top_surface(tile)
    half = tile.size / 2
    fig = plt.figure(figsize=(13, 5.5))
    ax = fig.add_subplot(1, 2, 1)
    im = ax.imshow(top.T, origin="lower", extent=(-half, half, -half, half), cmap="terrain")
    fig.colorbar(im, ax=ax, label="top surface height (m)")
    for b in tile.boxes:  # outline overhang boxes: the height map cannot show what is under them
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * b.half[:2]
        xy = corners @ np.array([[c, s], [-s, c]]) + b.center[:2]
        ax.plot(xy[:, 0], xy[:, 1], "k-", lw=0.6)
    for sp, g in zip(tile.spawns, tile.goals):
        ax.plot(*sp.position[:2], "bo")
        ax.arrow(*sp.position[:2], 0.4 * np.cos(sp.yaw), 0.4 * np.sin(sp.yaw), color="b", head_width=0.1)
        ax.plot(*g.position[:2], "r*", ms=12)
        ax.arrow(*g.position[:2], 0.4 * np.cos(g.heading), 0.4 * np.sin(g.heading), color="r", head_width=0.1)
        ax.annotate(f"{g.time:.1f}s", g.position[:2], xytext=(4, 4), textcoords="offset points", fontsize=7)
    ax.set(title=f"{tile.name} @ difficulty {tile.difficulty:.2f} (blue: spawn, red: goal)", xlabel="x (m)",
           ylabel="y (m)")
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    step = max(1, len(tile.grid) // 80)
    gx, gy = np.meshgrid(tile.grid[::step], tile.grid[::step], indexing="ij")
    ax3.plot_surface(gx, gy, tile.heights[::step, ::step], cmap="terrain", linewidth=0, antialiased=False)
    for b in tile.boxes:
        _draw_box(ax3, b)
    span = max(1.0, float(np.ptp(top)))
    ax3.set(xlabel="x", ylabel="y", zlabel="z", zlim=(float(top.min()), float(top.min()) + span),
            title="3-D view (hfield + boxes)")
    ax3.set_box_aspect((1, 1, max(0.15, span / tile.size)))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _draw_box(ax, b) -> None:
    import numpy as np
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    c, s = np.cos(b.yaw), np.sin(b.yaw)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    local = signs * np.asarray(b.half)
    v = local @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.asarray(b.center)
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    ax.add_collection3d(Poly3DCollection([v[f] for f in faces], facecolor="tan", edgecolor="k", linewidths=0.3,
                                         alpha=0.9))


def register_top_level(root: typer.Typer) -> None:
    """No top-level commands from this module (`add-terrain` lives with the pipeline commands)."""
