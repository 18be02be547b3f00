"""World builder: grid layout, one MjModel, heights and mesh agree with MuJoCo, tasks in the world frame."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from pydantic import ValidationError

from sim.config import EnvConfig
from sim.world import TaskSample, World, WorldConfig, allot_columns
from terrains.mesh import OVERHANG_CLEARANCE, _inside_box
from terrains.tile import TILE_SIZE

DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture(scope="module")
def world() -> World:
    cfg = WorldConfig(terrains={"walk": 1.0, "climb": 2.0, "tables": 1.0}, num_rows=3, num_cols=4, seed=7,
                      border=2.0)
    return World.build(cfg)


@pytest.fixture(scope="module")
def compiled(world):
    spec = mujoco.MjSpec()
    world.add_to(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_allot_columns_proportional_with_one_each():
    assert allot_columns([0.5, 0.25, 0.25], 8).tolist() == [4, 2, 2]
    assert allot_columns([0.97, 0.03], 10).tolist() == [9, 1]
    assert allot_columns([1.0, 1.0, 1.0], 3).tolist() == [1, 1, 1]
    a = allot_columns([5.0, 0.01, 0.01, 3.0], 7)
    assert a.sum() == 7 and a.min() >= 1 and a[0] > a[3]


@pytest.mark.parametrize("kwargs, field", [({"terrains": {"lava": 1.0}}, "lava"),
                                           ({"terrains": {"walk": 0.0}}, "proportion"),
                                           ({"terrains": {}}, "terrains"),
                                           ({"terrains": {"walk": 1.0, "jump": 1.0}, "num_cols": 1}, "num_cols"),
                                           ({"terrains": {"walk": 1.0}, "difficulty_range": (0.0, 1.5)}, "[0, 1]"),
                                           ({"terrains": {"walk": 1.0}, "num_rows": 0}, "num_rows")])
def test_bad_world_config_is_a_validation_error(kwargs, field):
    with pytest.raises(ValidationError, match=field.replace("[", r"\[").replace("]", r"\]")):
        WorldConfig(**kwargs)


def test_a_terrain_with_its_own_difficulty_range():
    w = World.build(WorldConfig(terrains={"walk": 1.0, "climb": 1.0}, num_rows=3,
                                difficulty_ranges={"climb": (0.0, 0.3)}))
    assert [[w.tile(r, c).difficulty for c in range(2)] for r in range(3)] == [[0.0, 0.0], [0.5, 0.15], [1.0, 0.3]]
    with pytest.raises(ValidationError, match=r"difficulty_ranges.jump: difficulties must lie in \[0, 1\]"):
        WorldConfig(terrains={"walk": 1.0}, difficulty_ranges={"jump": (0.0, 1.3)})
    with pytest.raises(ValidationError, match=r"difficulty_ranges.walk must satisfy"):
        EnvConfig(difficulty_ranges={"walk": (0.5, 0.2)})


def test_grid_layout(world):
    assert (world.num_rows, world.num_cols) == (3, 4)
    assert world.terrain_names == ["walk", "climb", "tables"]
    assert world.col_terrain.tolist() == [0, 1, 1, 2]
    np.testing.assert_allclose(world.row_difficulty, [0.0, 0.5, 1.0])
    for r in range(3):
        for c in range(4):
            t = world.tile(r, c)
            assert t.name == world.terrain_names[world.col_terrain[c]] and t.difficulty == world.row_difficulty[r]
    np.testing.assert_allclose(world.origin(2, 1), [2.5 * TILE_SIZE, 1.5 * TILE_SIZE])
    assert world.terrain_id("climb") == 1
    with pytest.raises(ValueError, match="walk, climb, tables"):
        world.terrain_id("jump")
    with pytest.raises(IndexError):
        world.tile(3, 0)
    rows, cols = world.locate(np.array([[1.0, 1.0], [23.9, 31.9], [-5.0, 100.0]]))
    assert rows.tolist() == [0, 2, 0] and cols.tolist() == [0, 3, 3]
    # default num_cols: one per terrain
    assert World.build(WorldConfig(terrains={"walk": 0.2, "jump": 0.8}, num_rows=1)).col_terrain.tolist() == [0, 1]


def test_one_model_with_named_terrain_geoms(world, compiled):
    model, _ = compiled
    names = [model.geom(i).name for i in range(model.ngeom)]
    assert model.nhfield == 1 and all(n.startswith("terrain_") for n in names)
    assert names.count("terrain_hfield") == 1 and sum(n.startswith("terrain_box_") for n in names) == len(world.boxes)
    assert len(world.boxes) == 3 * 5  # one table (top + 4 legs) per tables tile
    assert np.all(model.geom_contype == 0) and np.all(model.geom_conaffinity == 1)


def _edge_free(world, xy, margin=0.06):
    keep = np.ones(len(xy), bool)
    for b in world.boxes:
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        dx, dy = xy[:, 0] - b.center[0], xy[:, 1] - b.center[1]
        u, v = np.abs(c * dx + s * dy), np.abs(-s * dx + c * dy)
        keep &= ~((u <= b.half[0] + margin) & (v <= b.half[1] + margin)) | ((u <= b.half[0] - margin)
                                                                          & (v <= b.half[1] - margin))
    return keep


def test_heights_and_mesh_agree_with_mujoco(world, compiled):
    model, data = compiled
    rng = np.random.default_rng(0)
    xy = rng.uniform(-1.5, world.extent + 1.5, (600, 2))  # includes the border
    xy = xy[_edge_free(world, xy)]
    gid = np.zeros(1, np.int32)
    z_mj = np.array([20.0 - mujoco.mj_ray(model, data, np.array([x, y, 20.0]), DOWN, None, 1, -1, gid) for x, y in xy])
    # the elevation raster leaves table tops out (terrains.mesh.OVERHANG_CLEARANCE): there it holds what a ray cast
    # from just under the table top hits
    under = np.zeros(len(xy), bool)
    for b in (b for b in world.boxes if b.bottom >= OVERHANG_CLEARANCE):
        for k in np.flatnonzero(_inside_box(b, xy[:, 0], xy[:, 1])):
            z0 = b.bottom - 0.01
            under[k] = True
            z_ground = z0 - mujoco.mj_ray(model, data, np.array([*xy[k], z0]), DOWN, None, 1, -1, gid)
            assert world.heights(xy[k]) == pytest.approx(z_ground, abs=0.01)
    assert under.sum() >= 5  # the draw does reach under the tables
    np.testing.assert_allclose(world.heights(xy[~under]), z_mj[~under], atol=0.01)
    loc, ray, _ = world.mesh.ray.intersects_location(np.c_[xy, np.full(len(xy), 20.0)], np.tile(DOWN, (len(xy), 1)),
                                                      multiple_hits=False)
    z_mesh = np.full(len(xy), np.nan)
    z_mesh[ray] = loc[:, 2]
    np.testing.assert_allclose(z_mesh, z_mj, atol=0.01)
    assert len(world.mesh.faces) < 2 * np.prod(np.subtract(world.hfield.shape, 1))  # flat blocks were merged


def test_heights_shapes_and_outside(world):
    assert world.heights(np.zeros((5, 7, 2))).shape == (5, 7)
    assert world.heights(np.array([4.0, 4.0])).shape == ()
    far = np.array([[-50.0, 3.0], [3.0, 1e4], [world.extent[0] + 0.5, 5.0]])
    np.testing.assert_array_equal(world.heights(far), 0.0)
    # climb tile at the hardest row: the box top is ~1 m
    ox, oy = world.origin(2, 1)
    assert world.heights(np.array([ox + 2.75, oy])) == pytest.approx(1.0, abs=0.02)


def test_sample_tasks_world_frame(world):
    rows = np.array([0, 1, 2, 2, 1, 0] * 20)
    cols = np.array([0, 1, 2, 3, 3, 2] * 20)
    task = world.sample_tasks(rows, cols, np.random.default_rng(3))
    assert isinstance(task, TaskSample)
    n = len(rows)
    assert task.spawn_pos.shape == task.goal_pos.shape == (n, 3)
    assert task.spawn_yaw.shape == task.goal_heading.shape == task.goal_time.shape == (n,)
    origins = np.stack([world.origin(r, c) for r, c in zip(rows, cols)])
    assert np.all(np.abs(task.spawn_pos[:, :2] - origins) < TILE_SIZE / 2)
    assert np.all(np.abs(task.goal_pos[:, :2] - origins) < TILE_SIZE / 2)
    assert np.all(task.goal_pos[:, 0] > task.spawn_pos[:, 0] + 4.0) and np.all(task.goal_time > 5.0)
    np.testing.assert_allclose(world.heights(task.spawn_pos[:, :2]), task.spawn_pos[:, 2], atol=1e-5)
    np.testing.assert_allclose(world.heights(task.goal_pos[:, :2]), task.goal_pos[:, 2], atol=1e-5)
    again = world.sample_tasks(rows, cols, np.random.default_rng(3))
    np.testing.assert_array_equal(again.spawn_pos, task.spawn_pos)
    lanes = {round(float(y - o), 2) for y, o in zip(task.spawn_pos[:, 1], origins[:, 1])}
    assert len(lanes) == len(world.tile(0, 0).spawns)  # every pair gets used
    with pytest.raises(IndexError):
        world.sample_tasks(np.array([3]), np.array([0]), np.random.default_rng(0))


def test_same_seed_same_world():
    cfg = WorldConfig(terrains={"walk": 1.0, "stepping_stones": 1.0}, num_rows=2, seed=11)
    a, b = World.build(cfg), World.build(cfg)
    c = World.build(cfg.model_copy(update={"seed": 12}))
    np.testing.assert_array_equal(a.hfield, b.hfield)
    assert not np.array_equal(a.hfield, c.hfield)
    np.testing.assert_array_equal(World.build(cfg, np.random.default_rng(5)).hfield,
                                  World.build(cfg, np.random.default_rng(5)).hfield)


def test_bodies_collide_with_hfield_and_boxes(world):
    """Physics, not just rays: a ball dropped on a table top, into a climb box and on flat ground rests on them."""
    spec = mujoco.MjSpec()
    world.add_to(spec)
    ox, oy = world.origin(2, 3)  # tables at difficulty 1: top at 0.45 + 0.08
    table = next(b for b in world.tile(2, 3).boxes if b.bottom > 0.1)
    drops = {"table": (ox + table.center[0], oy + table.center[1], table.top),
             "box": (*(world.origin(2, 1) + (2.75, 0.5)), 1.0), "ground": (*(world.origin(0, 1) + (-2.75, 0.0)), 0.0)}
    for name, (x, y, _) in drops.items():
        body = spec.worldbody.add_body(name=name, pos=[x, y, 2.0])
        body.add_freejoint()
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], contype=1, conaffinity=0, mass=1.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=int(2.0 / model.opt.timestep))
    for name, (_, _, z_top) in drops.items():
        assert data.body(name).xpos[2] == pytest.approx(z_top + 0.1, abs=0.02), name


def test_height_sampler_kernels_agree_bit_for_bit():
    """The torch kernel (a GPU's) computes what the numpy one (the CPU's) does, inside the raster and beyond it."""
    import torch

    from sim.world import HeightSampler

    rng = np.random.default_rng(0)
    sampler = HeightSampler(rng.random((60, 40)), 0.05)
    xy = rng.uniform(-0.5, 3.5, size=(32, 50, 2))
    ref = sampler(xy)
    assert ref.dtype == np.float32 and (ref == 0).any() and (ref != 0).any()
    np.testing.assert_array_equal(sampler._torch(torch.from_numpy(xy)).numpy(), ref)
    np.testing.assert_array_equal(sampler(torch.from_numpy(xy)).numpy(), ref)
