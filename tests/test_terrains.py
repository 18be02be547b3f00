"""Terrain catalogue: every generator builds, compiles, agrees with MuJoCo's ray caster, puts spawns/goals on
reachable ground, scales with difficulty, and rejects bad input with one-line errors."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
import trimesh
from pydantic import ValidationError

from sim.world import World, WorldConfig
from terrains.catalogue import (BUILTINS, TerrainSpecError, UnknownTerrainError, generate, list_terrains,
                                register_user_terrain, terrain_fingerprint)
from terrains.mesh import surface_at, tile_mesh, top_surface
from terrains.rubble import RubbleConfig, rubble_mesh, save_rubble
from terrains.scan import ScanError, load_scan
from terrains.tile import RESOLUTION, TILE_SIZE

NAMES = list(BUILTINS)
EXPERT = ["walk", "climb", "climb_down", "jump", "tables", "rock_pile", "low_wall", "beams", "stepping_stones"]
DOWN = np.array([0.0, 0.0, -1.0])


def _tile(name: str, d: float, seed: int = 0):
    return generate(name, d, np.random.default_rng(seed))


def _one_tile_world(name: str, d: float):
    w = World.build(WorldConfig(terrains={name: 1.0}, num_rows=1, difficulty_range=(d, d), border=1.0))
    spec = mujoco.MjSpec()
    w.add_to(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return w, model, data


def _mj_heights(model, data, xy_world: np.ndarray, z0: float = 20.0) -> np.ndarray:
    gid = np.zeros(1, np.int32)
    return np.array([z0 - mujoco.mj_ray(model, data, np.array([x, y, z0]), DOWN, None, 1, -1, gid)
                     for x, y in xy_world])


def _away_from_box_edges(tile, xy: np.ndarray, margin: float = 0.01) -> np.ndarray:
    keep = np.ones(len(xy), bool)
    for b in tile.boxes:
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        dx, dy = xy[:, 0] - b.center[0], xy[:, 1] - b.center[1]
        u, v = np.abs(c * dx + s * dy), np.abs(-s * dx + c * dy)
        inside = (u <= b.half[0] + margin) & (v <= b.half[1] + margin)
        core = (u <= b.half[0] - margin) & (v <= b.half[1] - margin)
        keep &= ~inside | core
    return keep


@pytest.mark.parametrize("difficulty", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("name", NAMES)
def test_builds_compiles_and_raycast_mesh_matches_mujoco(name, difficulty):
    w, model, data = _one_tile_world(name, difficulty)
    tile = w.tile(0, 0)
    assert tile.name == name and tile.difficulty == difficulty
    assert model.nhfield == 1 and model.ngeom == 1 + len(tile.boxes) + 4
    rng = np.random.default_rng(1)
    xy = rng.uniform(-TILE_SIZE / 2 + 0.01, TILE_SIZE / 2 - 0.01, (400, 2))
    for b in tile.boxes:  # make sure box tops are sampled too
        xy = np.vstack([xy, np.asarray(b.center[:2]) + rng.uniform(-0.8, 0.8, (10, 2)) * b.half[:2]])
    xy = xy[_away_from_box_edges(tile, xy)]
    z_mj = _mj_heights(model, data, xy + w.origin(0, 0))
    mesh = tile_mesh(tile)
    loc, ray, _ = mesh.ray.intersects_location(np.c_[xy, np.full(len(xy), 20.0)], np.tile(DOWN, (len(xy), 1)),
                                               multiple_hits=False)
    z_mesh = np.full(len(xy), np.nan)
    z_mesh[ray] = loc[:, 2]
    np.testing.assert_allclose(z_mesh, z_mj, atol=0.01)
    np.testing.assert_allclose(surface_at(tile.heights, tile.boxes, xy, TILE_SIZE, RESOLUTION), z_mj, atol=0.01)


def _footprint(tile, x: float, y: float, hx: float = 0.3, hy: float = 0.2) -> np.ndarray:
    gx, gy = np.meshgrid(np.linspace(x - hx, x + hx, 13), np.linspace(y - hy, y + hy, 9), indexing="ij")
    return surface_at(tile.heights, tile.boxes, np.stack([gx, gy], -1), TILE_SIZE, RESOLUTION)


@pytest.mark.parametrize("difficulty", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("name", NAMES)
def test_spawns_and_goals_on_reachable_ground(name, difficulty):
    tile = _tile(name, difficulty, seed=3)
    assert len(tile.spawns) == len(tile.goals) >= 2
    for sp, g in zip(tile.spawns, tile.goals):
        for (x, y, z) in (sp.position, g.position):
            assert np.isfinite(z) and abs(x) < TILE_SIZE / 2 - 0.3 and abs(y) < TILE_SIZE / 2 - 0.3
            assert z == pytest.approx(float(surface_at(tile.heights, tile.boxes, np.array([x, y]), TILE_SIZE,
                                                       RESOLUTION)), abs=1e-9)
            foot = _footprint(tile, x, y)
            assert np.ptp(foot) < 0.15, f"{name}: uneven stance at ({x:.2f}, {y:.2f})"
            around = _footprint(tile, x, y, 0.8, 0.8)
            assert np.median(around) < z + 0.1, f"{name}: ({x:.2f}, {y:.2f}) sits in a pit"
            for b in tile.boxes:  # nothing solid where the robot's body goes
                c, s = np.cos(b.yaw), np.sin(b.yaw)
                u, v = c * (x - b.center[0]) + s * (y - b.center[1]), -s * (x - b.center[0]) + c * (y - b.center[1])
                over = abs(u) < b.half[0] + 0.45 and abs(v) < b.half[1] + 0.3
                assert not (over and b.bottom < z + 0.75 and b.top > z + 0.02), f"{name}: box over ({x}, {y})"
        assert g.position[0] - sp.position[0] > 4.0  # the course runs along +x, across the obstacle
        dist = np.linalg.norm(np.subtract(g.position, sp.position))
        assert dist / 0.8 < g.time < dist / 0.8 + 8.0
        assert -np.pi <= g.heading <= np.pi and -np.pi <= sp.yaw <= np.pi


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_tile(name):
    a, b, c = _tile(name, 0.7, seed=5), _tile(name, 0.7, seed=5), _tile(name, 0.7, seed=6)
    np.testing.assert_array_equal(a.heights, b.heights)
    assert a.boxes == b.boxes and a.spawns == b.spawns and a.goals == b.goals
    assert not (np.array_equal(a.heights, c.heights) and a.spawns == c.spawns and a.goals == c.goals)


@pytest.mark.parametrize("bad", [1.5, -0.1, float("nan")])
@pytest.mark.parametrize("name", ["walk", "tables", "scan", "climb_down_stones"])
def test_difficulty_outside_unit_interval_is_a_validation_error(name, bad):
    with pytest.raises(ValidationError):
        _tile(name, bad)


def test_unknown_terrain_lists_available_names():
    with pytest.raises(UnknownTerrainError) as err:
        _tile("lava", 0.5)
    msg = str(err.value)
    assert "'lava'" in msg and all(n in msg for n in NAMES) and "\n" not in msg


def _cell(v: float) -> int:
    """The grid index of tile coordinate v (x or y)."""
    return int(round((v + TILE_SIZE / 2) / RESOLUTION))


def _x_profile(tile, y: float = 0.0) -> np.ndarray:
    return top_surface(tile)[:, _cell(y)]


def test_obstacles_scale_with_difficulty():
    def measure(name, d):
        return _tile(name, d, seed=2)
    # climb: box height 0.1 -> ~1.0 m; climb_down the same from the spawn side
    for name in ("climb", "climb_down"):
        lo, hi = _x_profile(measure(name, 0.0)).max(), _x_profile(measure(name, 1.0)).max()
        assert lo == pytest.approx(0.1, abs=0.02) and hi == pytest.approx(1.0, abs=0.05)
    assert measure("climb_down", 1.0).spawns[0].position[2] == pytest.approx(1.0, abs=0.05)
    assert measure("climb", 1.0).goals[0].position[2] == pytest.approx(1.0, abs=0.05)
    # jump: gap width along the course, and depth >= 0.5 m
    for d, width in ((0.0, 0.1), (1.0, 1.0)):
        p = _x_profile(measure("jump", d))
        assert (p < -0.4).sum() * RESOLUTION == pytest.approx(width, abs=0.06) and p.min() <= -0.5
    # tables: clearance under the top falls
    clear = [min(b.bottom for b in measure("tables", d).boxes) for d in (0.0, 1.0)]
    tops = [max(b.bottom for b in measure("tables", d).boxes) for d in (0.0, 1.0)]
    assert clear == [0.0, 0.0] and tops[0] == pytest.approx(0.85) and tops[1] == pytest.approx(0.45)
    # low wall: taller and thicker
    w0, w1 = _x_profile(measure("low_wall", 0.0)), _x_profile(measure("low_wall", 1.0))
    assert w0.max() < w1.max() and (w0 > 0.1).sum() < (w1 > 0.1).sum()
    # beams: narrower; stepping stones: less stone area
    def beam_width(t):
        row = top_surface(t)[_cell(0.0)]  # x = 0, along y
        return (row > -0.2).sum() * RESOLUTION
    assert beam_width(measure("beams", 0.0)) > 2 * beam_width(measure("beams", 1.0))
    def stone_fraction(t):
        mid = top_surface(t)[int(2.5 / RESOLUTION):int(5.5 / RESOLUTION)]
        return (mid > -0.3).mean()
    assert stone_fraction(measure("stepping_stones", 0.0)) > 1.5 * stone_fraction(measure("stepping_stones", 1.0))
    for name in ("rock_pile", "arranged_rocks", "rubble", "gap_climb", "climb_down_stones", "walk"):
        assert top_surface(measure(name, 0.0)).max() < top_surface(measure(name, 1.0)).max(), name


def test_elevation_map_holds_the_ground_under_a_table_and_the_top_of_a_stone():
    table = _tile("tables", 1.0, seed=2)  # 0.45 m clearance: an overhang
    assert _x_profile(table).max() == pytest.approx(0.0, abs=1e-6)
    assert top_surface(table, overhangs=True)[:, _cell(0.0)].max() == pytest.approx(0.45 + 0.08)
    stones = _tile("stepping_stones", 0.5, seed=2)  # boxes standing on the pit floor are surfaces
    assert top_surface(stones).max() == pytest.approx(max(b.top for b in stones.boxes), abs=1e-6)


def test_stepping_stones_gaps_are_the_difficultys_including_the_first_and_last():
    # the stones fill the pit: the gap before the first row is no wider than the others (it once took up the
    # leftover, a 0.33 m trench at difficulty 0)
    for d, gap in ((0.0, 0.05), (0.3, 0.14)):
        tile = _tile("stepping_stones", d, seed=2)
        # box stones standing on the pit floor: vertical sides, which a height field's one-cell gap lacks
        assert tile.boxes and {round(b.bottom, 6) for b in tile.boxes} == {round(float(tile.heights.min()), 6)}
        widest = []
        for y in np.arange(-1.0, 1.0, 0.05):  # some line along x crosses a row of stones, not only gaps
            pit = np.append(_x_profile(tile, y) < -0.3, False)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], pit.astype(int)])))
            runs = edges[1::2] - edges[0::2]
            widest.append(runs.max() * RESOLUTION)
        assert min(widest) <= gap + 2 * RESOLUTION, (d, min(widest))


def test_climb_down_stones_are_boxes_around_the_platform():
    # drawn into the height field, its 5-8 cm gaps were V grooves that held the feet (as stepping stones' once did)
    tile = _tile("climb_down_stones", 0.1, seed=2)
    pit = float(tile.heights.min())
    assert pit == pytest.approx(-0.55) and {round(b.bottom, 6) for b in tile.boxes} == {round(pit, 6)}
    # the stones are in the top surface along the course, and not in the height field (a row across it: all pit)
    assert _x_profile(tile, 0.0)[_cell(-1.4):_cell(1.7)].max() > -0.01 and tile.heights[_cell(0.5)].max() == pit
    for b in tile.boxes:  # none buried whole under the platform (x -3.6 .. -1.6, |y| <= 3.2, 0.25 m high)
        x0, x1 = b.center[0] - b.half[0], b.center[0] + b.half[0]
        y0, y1 = b.center[1] - b.half[1], b.center[1] + b.half[1]
        assert not (x0 >= -3.6 and x1 <= -1.6 and y0 >= -3.2 and y1 <= 3.2), (x0, x1, y0, y1)
    assert tile.spawns[0].position[2] == pytest.approx(0.25)


def test_catalogue_lists_the_paper_sets():
    sets = {i.name: i.set for i in list_terrains()}
    assert all(sets[n] == "expert" for n in EXPERT)
    assert all(sets[n] == "finetune" for n in ("parkour_line", "scan", "rubble"))
    assert all(sets[n] == "unseen" for n in ("scan_test", "arranged_rocks", "gap_climb", "climb_down_stones"))
    assert all(i.source == "builtin" for i in list_terrains() if i.set != "user")


# --- meshes ------------------------------------------------------------------------------------------------------

def test_load_scan_formats_scale_and_up_axis(tmp_path):
    mesh = rubble_mesh(0.8, np.random.default_rng(0), RubbleConfig(lintels=1))
    mesh.export(tmp_path / "r.ply")
    ref = load_scan(tmp_path / "r.ply")
    assert ref.boxes and ref.heights.max() > 0.4  # the lintel became boxes, the heap the hfield
    for b in ref.boxes:  # overhang boxes float: the robot can pass under them
        assert b.bottom >= 0.3
    mm = mesh.copy()
    mm.apply_scale(1000.0)
    mm.export(tmp_path / "r_mm.stl")
    y_up = trimesh.Trimesh(mesh.vertices[:, [0, 2, 1]] * [1, 1, -1], mesh.faces, process=False)  # as exporters do
    y_up.export(tmp_path / "r_y.obj")
    for tile in (load_scan(tmp_path / "r_mm.stl", scale=0.001), load_scan(tmp_path / "r_y.obj", up="y")):
        diff = np.abs(tile.heights - ref.heights)
        assert np.median(diff) < 1e-3 and np.mean(diff < 0.02) > 0.97
        assert len(tile.boxes) == pytest.approx(len(ref.boxes), abs=2)


def _write(path, content: bytes):
    path.write_bytes(content)
    return path


@pytest.mark.parametrize("case", ["missing", "garbage", "empty", "points", "degenerate", "flat_line"])
def test_bad_mesh_is_one_line_naming_the_file(tmp_path, case):
    if case == "missing":
        path = tmp_path / "nope.ply"
    elif case == "garbage":
        path = _write(tmp_path / "junk.ply", b"ply\nformat nonsense\n\x00\x01\x02")
    elif case == "empty":
        path = _write(tmp_path / "empty.obj", b"# nothing here\n")
    elif case == "points":
        path = tmp_path / "cloud.ply"
        trimesh.PointCloud(np.random.default_rng(0).random((50, 3))).export(path)
    elif case == "degenerate":  # all triangles collapsed to a point
        path = tmp_path / "dot.stl"
        trimesh.Trimesh(vertices=np.zeros((3, 3)), faces=[[0, 1, 2]], process=False).export(path)
    else:  # a sliver: zero footprint in y
        path = tmp_path / "line.obj"
        trimesh.Trimesh(vertices=[[0, 0, 0], [2, 0, 0], [1, 0, 1]], faces=[[0, 1, 2]], process=False).export(path)
    with pytest.raises(ScanError) as err:
        load_scan(path)
    msg = str(err.value)
    assert str(path) in msg and "\n" not in msg


def test_bad_up_axis_is_rejected(tmp_path):
    path = save_rubble(tmp_path / "r.obj", 0.3)
    with pytest.raises(ScanError, match="up axis"):
        load_scan(path, up="w")


# --- user terrains -----------------------------------------------------------------------------------------------

def test_user_spec_terrain_round_trip(parkour_home, tmp_path):
    spec = _write(tmp_path / "tall.yaml", b"generator: climb\nparams:\n  height_range: [0.2, 0.3]\n")
    info = register_user_terrain("tall_box", spec=spec)
    assert info.set == "user" and info.source == str(parkour_home / "terrains" / "tall_box.yaml")
    assert _x_profile(generate("tall_box", 1.0, np.random.default_rng(0))).max() == pytest.approx(0.3)
    assert generate("tall_box", 1.0, np.random.default_rng(0)).name == "tall_box"
    first = terrain_fingerprint("tall_box")
    assert first == terrain_fingerprint("tall_box") != terrain_fingerprint("climb")
    register_user_terrain("tall_box", spec=_write(spec, b"generator: climb\nparams:\n  height_range: [0.2, 0.4]\n"))
    assert terrain_fingerprint("tall_box") != first
    world = World.build(WorldConfig(terrains={"walk": 1.0, "tall_box": 1.0}, num_rows=2))
    assert world.terrain_names == ["walk", "tall_box"] and world.tile(1, 1).name == "tall_box"


@pytest.mark.parametrize("text, field", [(b"generator: climb\nparams:\n  height_rnage: [0, 1]\n", "height_rnage"),
                                         (b"generator: climb\nparams:\n  height_range: tall\n", "height_range"),
                                         (b"generator: volcano\n", "generator"),
                                         (b"generatr: climb\n", "generatr"),
                                         (b"generator: [climb\n", "cannot read")])
def test_bad_user_spec_is_one_line_naming_file_and_field(parkour_home, tmp_path, text, field):
    spec = _write(tmp_path / "bad.yaml", text)
    with pytest.raises(TerrainSpecError) as err:
        register_user_terrain("bad_one", spec=spec)
    msg = str(err.value)
    assert str(spec) in msg and field in msg and "\n" not in msg
    assert not (parkour_home / "terrains" / "bad_one.yaml").exists()


def test_user_mesh_terrain_is_copied_and_fingerprinted(parkour_home, tmp_path):
    src = save_rubble(tmp_path / "site.ply", 0.6, seed=1)
    info = register_user_terrain("my_site", mesh=src)
    stored = parkour_home / "terrains" / "my_site.ply"
    assert info.set == "user" and info.source == str(stored) and stored.read_bytes() == src.read_bytes()
    src.unlink()  # the catalogue owns its copy
    tile = generate("my_site", 1.0, np.random.default_rng(0))
    assert tile.name == "my_site" and tile.heights.max() > 0.3
    first = terrain_fingerprint("my_site")
    save_rubble(stored, 0.6, seed=2)
    assert terrain_fingerprint("my_site") != first
    assert generate("my_site", 1.0, np.random.default_rng(0)).heights.max() != tile.heights.max()
    with pytest.raises(TerrainSpecError, match="built-in"):
        register_user_terrain("climb", mesh=stored)
    with pytest.raises(ScanError, match="junk.obj"):
        register_user_terrain("junk", mesh=_write(tmp_path / "junk.obj", b"nothing"))


def test_builtin_fingerprints_are_stable_and_distinct():
    prints = {n: terrain_fingerprint(n) for n in NAMES}
    assert len(set(prints.values())) == len(NAMES)
    assert prints == {n: terrain_fingerprint(n) for n in NAMES}


# --- CLI -----------------------------------------------------------------------------------------------------------

def test_cli_terrain_list_and_show(tmp_path):
    from typer.testing import CliRunner

    from orchestrator.cli import app

    runner = CliRunner()
    res = runner.invoke(app, ["terrain", "list", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output)
    assert {r["name"] for r in rows} >= set(NAMES) and all(set(r) == {"name", "set", "source"} for r in rows)
    out = tmp_path / "tables.png"
    res = runner.invoke(app, ["terrain", "show", "tables", "--difficulty", "0.8", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    res = runner.invoke(app, ["terrain", "show", "lava", "--difficulty", "0.5", "--out", str(out)])
    assert res.exit_code == 1 and "available" in res.output
