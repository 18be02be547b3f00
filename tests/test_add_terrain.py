"""`parkour add-terrain`: a mesh is checked when it is added (overwrite, scale, units, the up axis its geometry shows,
ground to stand on, a tile that cannot be made), gets a preview, and the one-line extension works for every shipped
pipeline wherever `--out` points."""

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


# a Z-up point (x, y, h) as a tool writes it with another up axis: rotations, as exporters use (no mirror)
WRITTEN = {"z": lambda v: v, "y": lambda v: v[:, [0, 2, 1]] * [1, 1, -1], "x": lambda v: v[:, [2, 0, 1]]}


def patch(path: Path, scale: float = 1.0, up: str = "z", tilt: float = 0.0, nan: int = 0) -> Path:
    """The same 6 x 6 m ground patch (gentle bumps, a 0.3 m mound off centre, faces wound upwards) in metres times
    `scale`, written with `up` as its up axis, tilted by `tilt` rad about y, with `nan` vertices made NaN."""
    from terrains.mesh import heightfield_faces

    x, y = np.meshgrid(np.linspace(-3, 3, 61), np.linspace(-3, 3, 61), indexing="ij")
    h = 0.05 * np.sin(2 * x) * np.cos(y) + 0.3 * np.exp(-((x - 1.0) ** 2 + (y - 0.5) ** 2) / 0.3)
    v = np.stack([x.ravel(), y.ravel(), h.ravel()], 1)
    c, s = np.cos(tilt), np.sin(tilt)
    v = v @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]).T
    v = WRITTEN[up](v) * scale
    v[:nan] = np.nan
    trimesh.Trimesh(v, heightfield_faces(61, 61), process=False).export(path)
    return path


def bumps(path: Path, scale: float = 1.0) -> Path:
    return patch(path, scale)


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

    # a mesh that loads but makes no tile is refused at add time, and a refused --replace keeps the old terrain
    upside_down = walls(tmp_path / "walls.ply")
    refused = add("down", "--mesh", str(upside_down))
    assert refused.exit_code == 2 and "no face facing up" in refused.output and "down" not in user_terrains()
    assert f"{upside_down}:" in refused.output  # the user's file, not the store's copy
    before = catalogue.terrain_fingerprint("site")
    replaced = add("site", "--mesh", str(upside_down), "--replace")
    assert replaced.exit_code == 2 and catalogue.terrain_fingerprint("site") == before


def tile_of(name: str):
    return catalogue.generate(name, 1.0, np.random.default_rng(0))


@pytest.mark.parametrize("unit", ["m", "cm"])
@pytest.mark.parametrize("up", ["z", "y", "x"])
def test_the_up_axis_is_found_from_the_mesh(tmp_path, parkour_home, up, unit):
    scale = 100.0 if unit == "cm" else 1.0
    ref = patch(tmp_path / "ref.obj")
    assert add("ref", "--mesh", str(ref)).exit_code == 0
    mesh = patch(tmp_path / f"{up}_{unit}.obj", scale, up)
    fixed = ["--scale", f"{1 / scale:g}"]
    as_given = add("site", "--mesh", str(mesh), *fixed)  # --up z, the default
    if up == "z":
        assert as_given.exit_code == 0, as_given.output
        assert "up axis z: 100% of its area faces along z" in as_given.output
        assert "its faces point to +z" in as_given.output
    else:  # refused in one line naming the file and the axis to pass, nothing written
        assert as_given.exit_code == 2 and f"{mesh}: with --up z it stands the wrong way" in as_given.output
        assert f"pass --up {up} (--force keeps --up z)" in as_given.output
        assert len(as_given.output.splitlines()) == 1
        assert user_terrains() == {"ref"} and not list((parkour_home / "terrains").glob("site*"))
        right = add("site", "--mesh", str(mesh), *fixed, "--up", up)
        assert right.exit_code == 0, right.output
        assert f"up axis {up}: 100% of its area faces along {up}" in right.output
    heights, expected = tile_of("site").heights, tile_of("ref").heights
    assert expected.max() > 0.25 and heights.max() == pytest.approx(expected.max(), abs=0.01)  # the mound on top
    # the same ground, the file's horizontal axes kept: a Y-up export exactly; an X-up one (h, x, y) turned about z
    turned = {"z": expected, "y": expected, "x": np.rot90(expected, 1)}[up]
    inside = (slice(22, -22),) * 2  # |x|, |y| < 2.9 m: rays on the patch's rim may hit or miss it
    assert np.abs(heights - turned)[inside].max() < 0.01
    in_cm = add("in_cm", "--mesh", str(patch(tmp_path / f"{up}_cm1.obj", 100.0, up)))  # --scale 1: the units hint
    assert "in centimetres? (--scale 0.01)" in in_cm.output
    assert (in_cm.exit_code, "pass --up" in in_cm.output) == ((0, False) if up == "z" else (2, True))


def test_force_keeps_an_up_axis_the_relief_disagrees_with(tmp_path, parkour_home):
    from terrains.rubble import RubbleConfig, rubble_mesh

    heap = rubble_mesh(0.7, np.random.default_rng(0), RubbleConfig(lintels=2))
    trimesh.Trimesh(heap.vertices, heap.faces[:, ::-1], process=False).export(tmp_path / "inward.ply")
    ok = add("inward", "--mesh", str(tmp_path / "inward.ply"))  # faces wound inward
    assert ok.exit_code == 0 and "its relief rises towards +z" in ok.output  # the relief, not the winding, decides
    upside_down = trimesh.Trimesh(heap.vertices * [1, -1, -1], heap.faces, process=False)
    upside_down.export(tmp_path / "down.ply")
    refused = add("down", "--mesh", str(tmp_path / "down.ply"))
    assert refused.exit_code == 2 and "pass --up -z (--force keeps --up z)" in refused.output
    forced = add("down", "--mesh", str(tmp_path / "down.ply"), "--force")
    assert forced.exit_code == 0 and "up axis z (--force; the mesh shows -z" in forced.output
    flipped = add("flipped", "--mesh", str(tmp_path / "down.ply"), "--up", "-z")
    assert flipped.exit_code == 0 and tile_of("flipped").heights.max() > 0.5  # the heap back on top
    assert user_terrains() == {"inward", "down", "flipped"}


@pytest.mark.parametrize("case, problem", [("walls", "no face facing up with --up z"),
                                           ("steep", "its ground is inclined 40 degrees with --up z, steeper than"),
                                           ("nan", "degenerate mesh (3 of 3721 vertices are NaN or infinite)")])
def test_bad_mesh_is_one_line_and_nothing_is_written(tmp_path, parkour_home, case, problem):
    mesh = {"walls": lambda p: walls(p), "steep": lambda p: patch(p, tilt=np.radians(40)),
            "nan": lambda p: patch(p, nan=3)}[case](tmp_path / f"{case}.obj")
    result = add("bad", "--mesh", str(mesh))
    assert result.exit_code == 2 and result.output.startswith(f"error: {mesh}: {problem}"), result.output
    assert len(result.output.splitlines()) == 1
    assert not (parkour_home / "terrains").exists() or not list((parkour_home / "terrains").iterdir())
    with pytest.raises(ValueError, match=str(mesh)):  # the library refuses it the same way, before writing
        catalogue.register_user_terrain("bad", mesh=mesh)
    assert not (parkour_home / "terrains").exists() or not list((parkour_home / "terrains").iterdir())


def test_a_slope_the_robot_stands_on_is_accepted(tmp_path, parkour_home):
    result = add("hill", "--mesh", str(patch(tmp_path / "hill.obj", tilt=np.radians(20))))
    assert result.exit_code == 0, result.output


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
