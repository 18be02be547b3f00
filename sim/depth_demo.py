"""`parkour sim depth-demo`: the four depth cameras at one pose on a catalogue tile, raw and after each step of the
paper's noise model, as one figure (a row per camera, a column per step)."""

from __future__ import annotations

import numpy as np


def demo_steps(terrain: str, difficulty: float, seed: int, x: float | None = None) -> tuple[dict, list[str], float]:
    """({step: images (1, cams, h, w)}, camera names, the noise model's max depth) with the base at the tile's first
    spawn, standing, facing along its lane; with `x`, at that x on the spawn's lane facing +x. A bad terrain name is a
    ValueError naming the known ones."""
    from sim.math import yaw_quat
    from sim.robot import anymal_d
    from sim.sensors.depth import DepthCameras
    from sim.sensors.noise import DepthNoiseConfig, DepthNoiseModel
    from sim.sensors.raycast import RayCaster
    from terrains.catalogue import generate
    from terrains.mesh import surface_at, tile_mesh

    tile = generate(terrain, difficulty, np.random.default_rng(seed))
    robot = anymal_d()
    spawn = tile.spawns[0]
    pos = np.array([spawn.position]) + np.array([0.0, 0.0, robot.nominal_base_height])
    yaw = spawn.yaw
    if x is not None:
        xy = np.array([[x, spawn.position[1]]])
        ground = surface_at(tile.heights, tile.boxes, xy, tile.size, tile.resolution)
        pos = np.c_[xy, ground + robot.nominal_base_height]
        yaw = 0.0
    cams = DepthCameras(RayCaster(tile_mesh(tile)), robot.cameras)  # the mounts training renders (the robot spec)
    cfg = DepthNoiseConfig()
    noise = DepthNoiseModel(cfg, 1, cams.num_cams, np.random.default_rng(seed))
    return noise.steps(cams.render(pos, yaw_quat(np.array([yaw])))), [m.name for m in cams.mounts], cfg.max_depth


def save_demo_figure(steps: dict, camera_names: list[str], out: str, title: str, max_depth: float) -> None:
    """One row per camera, one column per processing step (raw first); empty/no-hit pixels drawn at max depth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
