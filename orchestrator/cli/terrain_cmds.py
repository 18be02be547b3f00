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


def render_tile(tile, out: Path, note: str | None = None) -> None:
    """The tile's top view and 3-D view as a PNG; `note` (e.g. which axis a scan was taken with as up, and why) is
    written under them."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from terrains.mesh import top_surface

    top = top_surface(tile, overhangs=True)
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
    fig.tight_layout(rect=(0, 0.06 if note else 0, 1, 1))
    if note:
        fig.text(0.01, 0.01, textwrap.fill(note, 180), fontsize=8, va="bottom")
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


def _fail(message: str, code: int = 2):
    from orchestrator.clitools import fail

    fail(message, code)


def _snapshot(home: Path, name: str) -> dict[Path, bytes]:
    """The files a user terrain `name` has now (its spec and mesh), to put back if replacing it fails."""
    return {p: p.read_bytes() for p in home.glob(f"{name}.*")} if home.is_dir() else {}


def _restore(home: Path, name: str, before: dict[Path, bytes]) -> None:
    for p in home.glob(f"{name}.*"):
        if p not in before:
            p.unlink()
    for p, data in before.items():
        p.write_bytes(data)


def _check_mesh(mesh: Path, scale: float, up: str, force: bool) -> tuple[str, list[str]]:
    """Units from the mesh's extent (warnings), then `scan.check_mesh`: (which axis is taken as up and why, the
    warnings); a mesh that cannot become a terrain fails here, before anything is written."""
    import typing

    from terrains import scan
    from terrains.mesh import mesh_checks
    from terrains.orient import find_up
    from terrains.tile import TILE_SIZE

    if up not in typing.get_args(scan.UpAxis):
        _fail(f"--up must be one of {', '.join(typing.get_args(scan.UpAxis))}, got {up!r}")
    hints: list[str] = []
    try:
        raw = scan.read_mesh(mesh)  # unreadable, empty, NaN vertices
        found = find_up(raw.vertices, raw.faces)
        errors, hints = mesh_checks(raw.vertices, scale, up, TILE_SIZE, extent_up=found.axis is None)
        if errors:
            _fail(f"{mesh}: {errors[0]}")
        for h in hints:
            typer.echo(f"warning: {mesh}: {h}", err=True)
        note = scan.check_mesh(mesh, scale, up, force)  # up axis, a face facing up, ground not too steep
    except ValueError as e:
        _fail(f"{e}{'; ' + '; '.join(hints) if hints else ''}")
    if not found.agrees(up):
        typer.echo(f"warning: {mesh}: {note}", err=True)
    return note, hints


def add_terrain(name: str = typer.Argument(..., help="New terrain name (lowercase, digits, _)."),
                mesh: Path | None = typer.Option(None, "--mesh", help="A mesh file (.ply, .obj, .stl, ...)."),
                spec: Path | None = typer.Option(None, "--spec", help="A terrain spec YAML."),
                pipeline: Path | None = typer.Option(None, "--pipeline", help="Extend this pipeline."),
                mix: float = typer.Option(0.03, "--mix", help="Sample fraction of the new terrain (1: alone)."),
                out: Path | None = typer.Option(None, "--out", help="Write the extended pipeline here (relative "
                                                "paths in it are rewritten to hold from there)."),
                in_place: bool = typer.Option(False, "--in-place", help="Edit --pipeline itself."),
                scale: float = typer.Option(1.0, "--scale", help="Mesh units to metres (0.01: centimetres)."),
                up: str = typer.Option("z", "--up", help="The mesh's up axis (x, y, z, or -x, -y, -z for a mesh "
                                       "upside down along it)."),
                force: bool = typer.Option(False, "--force", help="Keep --up where the mesh's geometry shows "
                                           "another up axis."),
                replace: bool = typer.Option(False, "--replace", help="Overwrite a user terrain of this name."),
                preview: Path | None = typer.Option(None, "--preview", help="PNG of the new terrain's tile "
                                                    "(default: next to its spec in $PARKOUR_HOME/terrains).")) -> None:
    """Add a terrain to the catalogue (checked: units from the mesh's extent, the up axis from its face normals
    and relief, ground the robot can stand on, a tile generated, a preview rendered); with --pipeline, append a
    repeated fine-tune on it (and its evaluation)."""
    import numpy as np

    from orchestrator.clitools import load_or_fail
    from orchestrator.errors import PipelineError
    from orchestrator.extend import extend_pipeline, new_entries

    if (mesh is None) == (spec is None):
        _fail("give exactly one of --mesh FILE or --spec FILE.yaml")
    if not 0.0 < mix <= 1.0:
        _fail(f"--mix must be in (0, 1], got {mix}")
    base = load_or_fail(pipeline) if pipeline else None
    try:
        if base is not None:
            new_entries(base, name, mix)  # fail before touching the catalogue
    except PipelineError as e:
        _fail(str(e))
    from terrains import catalogue
    existing = {i.name: i for i in catalogue.list_terrains()}
    if name in existing and existing[name].set == "user" and not replace:
        _fail(f"terrain {name!r} exists ({existing[name].source}); pass --replace to overwrite it")
    note, hints = _check_mesh(mesh, scale, up, force) if mesh is not None else (None, [])
    home = catalogue.terrains_home()
    before = _snapshot(home, name)
    try:
        info = catalogue.register_user_terrain(name, mesh=mesh, spec=spec, scale=scale, up=up, force=force)
        tile = catalogue.generate(name, 0.5, np.random.default_rng(0))  # what `terrain show` and training will do
    except (ValueError, OSError) as e:
        _restore(home, name, before)
        message = str(e).replace(str(home / f"{name}{mesh.suffix.lower()}"), str(mesh)) if mesh else str(e)
        _fail(f"{message}{'; ' + '; '.join(hints) if hints else ''}")
    target = preview or home / f"{name}.png"
    render_tile(tile, target, note)
    typer.echo(f"terrain {info.name} added ({info.source}); preview: {target}" + (f"; {note}" if note else ""))
    if base is None:
        return
    try:
        written, ids = extend_pipeline(pipeline, name, mix, out=out, in_place=in_place)
    except PipelineError as e:
        _fail(str(e))
    typer.echo(f"{written}: added stages {', '.join(ids)} — run it with `parkour pipeline run {written}`")


def register_top_level(root: typer.Typer) -> None:
    """`add-terrain` (registered by orchestrator.cli.pipeline's register_top_level, beside the pipeline commands)."""
