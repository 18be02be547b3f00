"""`parkour add-terrain`: a mesh is checked when it is added (overwrite, scale, units, up axis, a tile that cannot be
made), gets a preview, and the one-line extension works for every shipped pipeline wherever `--out` points."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.loader import load_pipeline
from orchestrator.plan import plan
from registry import Registry

trimesh = pytest.importorskip("trimesh")
catalogue = pytest.importorskip("terrains.catalogue")
ROOT = Path(__file__).resolve().parents[1]


def bumps(path: Path, scale: float = 1.0, y_up: bool = False) -> Path:
    """A 6 x 6 m bumpy patch in metres times `scale`; `y_up` swaps y and z."""
    from terrains.mesh import heightfield_faces

    x, y = np.meshgrid(np.linspace(-3, 3, 31), np.linspace(-3, 3, 31), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), (0.1 * np.sin(x) * np.cos(y)).ravel()], 1) * scale
    faces = heightfield_faces(31, 31)
    trimesh.Trimesh(v[:, [0, 2, 1]] if y_up else v, faces, process=False).export(path)
    return path


def walls(path: Path) -> Path:
    """Four 1 m walls round a 6 x 6 m square, no floor: a mesh that loads, but has no surface to stand on."""
    box = trimesh.creation.box((6.0, 6.0, 1.0))
    trimesh.Trimesh(box.vertices, box.faces[np.abs(box.face_normals[:, 2]) < 0.5], process=False).export(path)
    return path


def add(*args: str):
    return CliRunner().invoke(app, ["add-terrain", *args])


def user_terrains() -> set[str]:
    return {t.name for t in catalogue.list_terrains() if t.set == "user"}


def test_checks_when_a_mesh_is_added(tmp_path, parkour_home):
    mesh = bumps(tmp_path / "site.ply")
    first = add("site", "--mesh", str(mesh), "--preview", str(tmp_path / "site.png"))
    assert first.exit_code == 0, first.output
    assert (tmp_path / "site.png").stat().st_size > 10_000 and "preview:" in first.output

    again = add("site", "--mesh", str(mesh))
    assert again.exit_code == 2 and "pass --replace" in again.output
    assert add("site", "--mesh", str(mesh), "--replace").exit_code == 0

    bad_scale = add("other", "--mesh", str(mesh), "--scale", "-1")
    assert bad_scale.exit_code == 2 and "--scale must be > 0" in bad_scale.output and user_terrains() == {"site"}

    cm = add("in_cm", "--mesh", str(bumps(tmp_path / "cm.ply", scale=100.0)))
    assert cm.exit_code == 0 and "in centimetres? (--scale 0.01)" in cm.output
    assert "only its central 8 x 8 m become the terrain" in cm.output
    y_up = add("y_up", "--mesh", str(bumps(tmp_path / "y.ply", y_up=True)))
    assert y_up.exit_code == 0 and "its up axis looks like y (--up y)" in y_up.output

    # a mesh that loads but makes no tile is refused at add time, and a refused --replace keeps the old terrain
    upside_down = walls(tmp_path / "walls.ply")
    refused = add("down", "--mesh", str(upside_down))
    assert refused.exit_code == 2 and "no upward-facing surface" in refused.output and "down" not in user_terrains()
    assert f"{upside_down}:" in refused.output  # the user's file, not the store's copy
    before = catalogue.terrain_fingerprint("site")
    replaced = add("site", "--mesh", str(upside_down), "--replace")
    assert replaced.exit_code == 2 and catalogue.terrain_fingerprint("site") == before


SHIPPED = sorted(p.name for p in (ROOT / "pipelines").glob("*.yaml"))


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_pipeline_extends_to_any_out(tmp_path, store_home, name):
    mesh = bumps(tmp_path / "site.ply")
    out = tmp_path / "elsewhere" / "deeper" / f"{name}"
    out.parent.mkdir(parents=True)
    result = add("site", "--mesh", str(mesh), "--pipeline", str(ROOT / "pipelines" / name), "--out", str(out))
    assert result.exit_code == 0, result.output
    grown, original = load_pipeline(out), load_pipeline(ROOT / "pipelines" / name)
    assert set(grown.stages) - set(original.stages) == {"finetune_site", "evaluate_site"}
    keys = {r.id: r.key for r in plan(original, Registry()) if r.key}
    assert keys and {r.id: r.key for r in plan(grown, Registry()) if r.id in keys} == keys  # the same stages
