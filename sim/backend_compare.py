"""`parkour sim compare-backends`: the same world, start, randomisation and actions on `mujoco.batch` and on MuJoCo
Warp, and the same poses seen by Embree and by Warp's mesh BVH (elevation map, depth cameras).

The actions: PD holding the stand for the first half, then the stand plus small random targets from a seeded
generator. Contact solvers differ in float width and iteration order, so trajectories drift apart over time; the
report says when they part (base position or a joint beyond the tolerance).
"""

from __future__ import annotations

import numpy as np

BASE_TOL_M = 0.02
JOINT_TOL_RAD = 0.05


def compare_backends(num_envs: int = 4, steps: int = 50, seed: int = 0, target_std: float = 0.15,
                     terrain: str = "walk", difficulty: float = 0.5, device: str = "cpu",
                     randomize: bool = True) -> dict:
    """Both backends from one seeded world and start, stepped with the same targets; the trajectories' largest
    gaps, the step they part, and how far the two ray casters' pictures differ at the final poses."""
    if num_envs < 1 or steps < 1:
        raise ValueError(f"compare-backends: need num_envs >= 1 and steps >= 1, got {num_envs}, {steps}")
    rng = np.random.default_rng(seed)
    cfg, world, backends, pose = _twin_backends(num_envs, seed, terrain, difficulty, device, randomize, rng)
    targets = [pose if k < steps // 2 else pose + rng.normal(0.0, target_std, pose.shape) for k in range(steps)]
    base_err, joint_err, parted, final = _step_both(backends, targets, cfg.decimation)
    return {
        "num_envs": num_envs, "steps": steps, "seed": seed, "terrain": terrain, "difficulty": difficulty,
        "randomized": randomize, "warp_device": device, "nconmax": backends["warp"].nconmax,
        "njmax": backends["warp"].njmax,
        "max_base_pos_err_m": round(max(base_err), 6),
        "max_joint_pos_err_rad": round(max(joint_err), 6),
        "base_pos_err_m_at_end": round(base_err[-1], 6),
        "parted_at_step": parted, "tolerance": {"base_pos_m": BASE_TOL_M, "joint_pos_rad": JOINT_TOL_RAD},
        **_perception_gaps(world, final, device, cfg.depth_noise.max_depth),
        "nan_resets": int(sum(b.nan_resets.sum() for b in backends.values())),
    }


def _twin_backends(num_envs: int, seed: int, terrain: str, difficulty: float, device: str, randomize: bool, rng):
    """(env config, world, {"batch", "warp"} backends, standing pose): one world, the same randomisation draws and
    every robot reset at its spawn, 5 cm above its standing height, on both."""
    from sim.backend import BatchBackend
    from sim.backend_warp import WarpBackend
    from sim.config import DomainRandomization, EnvConfig
    from sim.math import yaw_quat
    from sim.model import build_model
    from sim.robot import anymal_d
    from sim.world import World, WorldConfig

    cfg = EnvConfig()
    robot = anymal_d(cfg.pd_stiffness, cfg.pd_damping)
    world = World.build(WorldConfig(terrains={terrain: 1.0}, num_rows=1, difficulty_range=(difficulty, difficulty),
                                    seed=seed), rng)
    model, index = build_model(robot, world.add_to)
    backends = {"batch": BatchBackend(model, index, robot, num_envs, nthread=1),
                "warp": WarpBackend(model, index, robot, num_envs, device=device)}
    if randomize:
        dr = DomainRandomization()
        draws = dict(friction=rng.uniform(*dr.friction_range, num_envs),
                     added_mass=rng.uniform(*dr.added_mass_range, num_envs),
                     motor_strength=rng.uniform(*dr.motor_strength_range, num_envs))
        for b in backends.values():
            b.randomize(**draws)
    task = world.sample_tasks(np.zeros(num_envs, np.int64), np.zeros(num_envs, np.int64), rng)
    base = task.spawn_pos + np.array([0.0, 0.0, robot.nominal_base_height + 0.05])
    pose = np.tile(robot.default_pose(), (num_envs, 1))
    for b in backends.values():
        b.reset(np.arange(num_envs), base, yaw_quat(task.spawn_yaw), pose)
    return cfg, world, backends, pose


def _step_both(backends: dict, targets: list[np.ndarray], decimation: int):
    """(largest base gap per step, largest joint gap per step, first step beyond a tolerance or None, warp's final
    state), stepping both backends through the same PD targets."""
    base_err, joint_err, parted, states = [], [], None, {}
    for k, tgt in enumerate(targets):
        for name, b in backends.items():
            b.set_targets(tgt)
            b.step(decimation)
            states[name] = b.state().numpy()
        a, w = states["batch"], states["warp"]
        base_err.append(float(np.abs(a.base_pos - w.base_pos).max()))
        joint_err.append(float(np.abs(a.joint_pos - w.joint_pos).max()))
        if parted is None and (base_err[-1] > BASE_TOL_M or joint_err[-1] > JOINT_TOL_RAD):
            parted = k
    return base_err, joint_err, parted, states["warp"]


def _perception_gaps(world, st, device: str, far: float) -> dict:
    """Embree against Warp's mesh BVH at the poses `st` (the warp trajectory's final ones: the casters only differ in
    their BVH and float rounding): elevation maps, and depth images clipped at `far` as the noise model keeps them."""
    from sim.layout import ELEVATION_FINE
    from sim.math import mat_yaw
    from sim.robot import ANYMAL_D_MOUNTS
    from sim.sensors.depth import DepthCameras
    from sim.sensors.elevation import sample_elevation
    from sim.sensors.raycast import RayCaster
    from sim.sensors.warp_raycast import WarpRayCaster, top_surface

    embree, bvh = RayCaster(world.mesh, num_threads=1), WarpRayCaster(world.mesh, device=device)
    z_top = float(world.mesh.vertices[:, 2].max()) + 1.0
    heading = mat_yaw(st.rot)
    maps = {name: sample_elevation(top_surface(c, z_top), st.base_pos, heading, ELEVATION_FINE)
            for name, c in (("embree", embree), ("warp", bvh))}
    raster = sample_elevation(world.heights, st.base_pos, heading, ELEVATION_FINE)
    images = {name: np.minimum(DepthCameras(c, ANYMAL_D_MOUNTS).render(st.base_pos, st.base_quat, max_depth=far), far)
              for name, c in (("embree", embree), ("warp", bvh))}
    embree.close()
    depth_diff = np.abs(images["embree"] - images["warp"])
    return {"elevation_max_err_m": float(np.abs(maps["embree"] - maps["warp"]).max()),
            "elevation_raster_max_err_m": float(np.abs(maps["warp"] - raster).max()),
            "depth_mean_abs_err_m": float(depth_diff.mean()),
            "depth_pixels_off_by_1cm": round(float((depth_diff > 0.01).mean()), 6),
            "depth_pixels_hit": round(float((images["embree"] < far).mean()), 4)}  # the rest lie beyond the clip
