"""`parkour sim depth-bench`: what the four depth cameras cost — the ray-cast render and the paper's noise model —
for a batch of robots standing at random places and headings on one catalogue tile."""

from __future__ import annotations

import time
from typing import Iterator

import numpy as np


def bench_depth(terrain: str, difficulty: float, num_envs: list[int], threads: int, repeats: int,
                seed: int) -> Iterator[dict]:
    """One result per env count (best of `repeats` after a warm-up): render and noise ms, rays/s. The tile is
    generated here, before the first result: a bad terrain name is a ValueError naming the known ones."""
    from sim.robot import anymal_d
    from sim.sensors.depth import DepthCameras
    from sim.sensors.raycast import RayCaster
    from terrains.catalogue import generate
    from terrains.mesh import tile_mesh

    rng = np.random.default_rng(seed)
    tile = generate(terrain, difficulty, rng)
    caster = RayCaster(tile_mesh(tile), num_threads=threads)
    robot = anymal_d()
    cams = DepthCameras(caster, robot.cameras)  # the mounts training renders (the robot spec)
    return (_time_batch(tile, caster, cams, n, robot.nominal_base_height, threads, repeats, rng) for n in num_envs)


def _time_batch(tile, caster, cams, n: int, base_height: float, threads: int, repeats: int, rng) -> dict:
    from sim.math import yaw_quat
    from sim.sensors.noise import DepthNoiseConfig, DepthNoiseModel
    from terrains.mesh import surface_at

    half = tile.size / 2 - 1.0
    xy = rng.uniform(-half, half, (n, 2))
    pos = np.c_[xy, surface_at(tile.heights, tile.boxes, xy, tile.size, tile.resolution) + base_height]
    quat = yaw_quat(rng.uniform(-np.pi, np.pi, n))
    noise_cfg = DepthNoiseConfig()
    noise = DepthNoiseModel(noise_cfg, n, cams.num_cams, rng)
    far = noise_cfg.max_depth  # the env's stream stops rays at the noise model's clip, as here
    cams.render(pos, quat, max_depth=far)  # warm-up
    render, apply = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        img = cams.render(pos, quat, max_depth=far)
        t1 = time.perf_counter()
        noise.apply(img)
        render.append(t1 - t0)
        apply.append(time.perf_counter() - t1)
    return {"num_envs": n, "cams": cams.num_cams, "threads": threads, "triangles": caster.num_triangles,
            "render_ms": round(1e3 * min(render), 2), "noise_ms": round(1e3 * min(apply), 2),
            "rays_per_s": round(img.size / min(render))}
