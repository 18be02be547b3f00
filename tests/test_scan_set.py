"""The scan family and its split: `scan` trains only on meshes of the training part, `scan_test` evaluates only on
the held-out part, the two never share a mesh, and both parts hold every kind. And the up axis a mesh's geometry
shows (terrains/orient.py), whichever way it was written."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from terrains.catalogue import BUILTINS, generate
from terrains.orient import find_up
from terrains.rubble import RubbleConfig, rubble_mesh
from terrains.scan import ScanConfig, _mesh_raster, mesh_to_tile
from terrains.scanset import KINDS, family_mesh, mesh_seed, part_of

trimesh = pytest.importorskip("trimesh")


def _digest(mesh) -> str:
    return hashlib.sha256(np.ascontiguousarray(mesh.vertices).tobytes()).hexdigest()


@pytest.mark.parametrize("name, part", [("scan", "train"), ("scan_test", "test")])
def test_each_terrain_builds_its_tiles_from_its_own_part(name, part):
    """Replaying the terrain's draws: every tile is exactly the tile of a mesh of its part, and no other."""
    for seed in range(6):
        d = seed / 5
        tile = generate(name, d, np.random.default_rng(seed))
        replay = np.random.default_rng(seed)
        mesh_id = mesh_seed(part, replay)
        assert part_of(mesh_id) == part
        _, mesh = family_mesh(mesh_id, d)
        expected = mesh_to_tile(_mesh_raster(mesh, ScanConfig().min_clearance, name), name, d, replay, ScanConfig())
        np.testing.assert_array_equal(tile.heights, expected.heights)
        assert tile.boxes == expected.boxes and tile.spawns == expected.spawns


def test_no_test_mesh_is_ever_a_training_mesh():
    rng = np.random.default_rng(0)
    train = {mesh_seed("train", rng) for _ in range(2000)}
    test = {mesh_seed("test", rng) for _ in range(2000)}
    assert train.isdisjoint(test) and {part_of(s) for s in train} == {"train"} and {part_of(s) for s in test} == {
        "test"}
    # the same draw gives the two parts different meshes (the seeds differ in parity), at every difficulty
    for k in range(8):
        a, b = mesh_seed("train", np.random.default_rng(k)), mesh_seed("test", np.random.default_rng(k))
        assert b == a + 1
        for d in (0.0, 1.0):
            assert _digest(family_mesh(a, d)[1]) != _digest(family_mesh(b, d)[1])
    assert BUILTINS["scan_test"].set == "unseen" and BUILTINS["scan"].set == "finetune"


def test_both_parts_hold_every_kind_and_the_kinds_grow_with_difficulty():
    for part, offset in (("train", 0), ("test", 1)):
        kinds = {family_mesh(2 * k + offset, 0.5)[0] for k in range(40)}
        assert kinds == set(KINDS), part
    for kind in KINDS:
        seed = next(s for s in range(100) if family_mesh(s, 0.0)[0] == kind)
        heights = []
        for d in (0.0, 1.0):
            mesh = family_mesh(seed, d)[1]
            assert np.isfinite(mesh.vertices).all() and find_up(mesh.vertices, mesh.faces).up == "z", kind
            heights.append(mesh.vertices[:, 2].max())
        assert heights[1] > heights[0] + 0.05, kind


UP = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1), "-x": (-1, 0, 0), "-y": (0, -1, 0), "-z": (0, 0, -1)}


@pytest.mark.parametrize("up", list(UP))
@pytest.mark.parametrize("inward", [False, True])
def test_the_up_axis_of_a_heap_written_any_way_up(up, inward):
    heap = rubble_mesh(0.7, np.random.default_rng(1), RubbleConfig(lintels=2))
    heap.apply_transform(trimesh.geometry.align_vectors((0, 0, 1), UP[up]))
    faces = heap.faces[:, ::-1] if inward else heap.faces
    found = find_up(heap.vertices, faces)
    assert (found.up, found.cue) == (up, "relief")  # winding-independent: inward-wound faces do not fool it
    assert found.agrees(up) and not found.agrees("-" + up if up[0] != "-" else up[1:])


def test_a_body_that_does_not_show_an_axis_leaves_up_as_given():
    cube = trimesh.creation.box((2.0, 2.0, 2.0))
    found = find_up(cube.vertices, cube.faces)
    assert found.axis is None and all(found.agrees(u) for u in UP) and "--up as given" in found.note("y")
