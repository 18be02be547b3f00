"""`parkour bench train`: PPO iteration throughput of the expert kind's training path against collection alone and
against bare physics of the same world.

Targets: a whole iteration (collect + update) >= 0.6 x collection and >= 0.6 x bare physics. The
yardstick is `mujoco.batch` stepping the model `sim.model.build_model` compiles by default for the same robot and
world, with as many robots on as many threads, from the training's own states (copied in before each round) and
constant targets: no observations, rewards, resets or policy. Iterations and physics rounds alternate, so each ratio
is taken between two measurements under the same machine load; the CPU-time ratio (process CPU seconds per step) is
what a loaded machine distorts least. The runs are the real expert stage's: same env, PPO config and loop.
"""

from __future__ import annotations

import os
import platform
import resource
import time

import mujoco
import numpy as np
import torch

from stages.expert.config import ExpertConfig


def cpu_model() -> str:
    """The CPU's model name (what `lscpu` prints), for the record beside every figure."""
    try:
        with open("/proc/cpuinfo") as f:
            return next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        return platform.processor() or platform.machine()


class Yardstick:
    """Bare physics of `env`'s world: the default-compiled model of its robot (with the leg capsules colliding, as
    they do by default, whatever `env.leg_capsules`), stepped as a batch of the same size.
    On the warp backend: a second warp backend on the env's device, restarted each round from the env's poses and
    targets at rest (Warp's arrays are not copied across)."""

    def __init__(self, env, nthread: int):
        from sim.model import build_model
        from sim.robot import anymal_d

        self.env = env
        # leg_capsules: false is anymal_d's alone (the env refuses it with a robot of its own)
        robot = env.robot if env.cfg.leg_capsules else anymal_d(env.cfg.pd_stiffness, env.cfg.pd_damping)
        model, index = build_model(robot, env.world.add_to)
        if env.backend_name != "batch":
            from sim.backend import make_backend

            self.warp = make_backend(env.backend_name, env.sim_device, model, index, env.robot, env.num_envs)
            return
        from mujoco.batch import Batch

        self.warp = None
        self.batch = Batch(model, nsim=env.num_envs, nthread=nthread)
        self.fields = ("qpos", "qvel", "ctrl")
        self._views = {k: self.batch.bind(k) for k in self.fields}

    def time(self, policy_steps: int) -> tuple[float, float]:
        """(wall s, process CPU s) of `policy_steps` steps from the env's current states."""
        if self.warp is not None:
            return self._time_warp(policy_steps)
        src = self.env.backend.batch
        for k in self.fields:
            self._views[k][:] = src.bind(k)
        self.batch.forward()
        nstep = self.env.cfg.decimation
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(policy_steps):
            self.batch.step(nstep=nstep, stage=mujoco.mjtStage.mjSTAGE_VEL)
        return time.perf_counter() - t0, time.process_time() - c0

    def _time_warp(self, policy_steps: int) -> tuple[float, float]:
        s, nstep = self.env.backend.state().numpy(), self.env.cfg.decimation
        self.warp.reset(np.arange(self.env.num_envs), s.base_pos, s.base_quat, s.joint_pos)
        self.warp.set_targets(self.env.targets)
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(policy_steps):
            self.warp.bare_step(nstep)
        self.warp.qpos(0)  # a host read: on a GPU the launches are asynchronous until then
        return time.perf_counter() - t0, time.process_time() - c0


def _spread(values: list[float], digits: int = 3) -> dict:
    return {"median": round(float(np.median(values)), digits),
            "range": [round(float(min(values)), digits), round(float(max(values)), digits)]}


def bench_train(cfg: ExpertConfig, ctx, iterations: int = 5) -> dict:
    """Time `iterations` PPO iterations after one warm-up, each followed by as many steps of bare physics; `ctx` is a
    stage context (its workdir is scratch; its `num_threads` is the update's and, unless `env.nthread` is set, the
    physics' threads)."""
    from rsl_rl.runners import OnPolicyRunner

    from sim.env import ParkourEnv
    from stages.rl_config import expert_ppo_cfg
    from stages.training import policy_device, run_iterations

    threads = max(1, int(ctx.num_threads))
    if "nthread" not in cfg.env.model_fields_set:
        cfg = cfg.model_copy(update={"env": cfg.env.with_values(nthread=threads)})
    torch.manual_seed(cfg.seed)
    t0 = time.perf_counter()
    env = ParkourEnv(cfg.env_config())
    train_cfg = expert_ppo_cfg(cfg.ppo, cfg.actor_obs)
    runner = OnPolicyRunner(env, train_cfg, log_dir=None, device=policy_device(env))
    yardstick = Yardstick(env, env.cfg.nthread)
    build_s = time.perf_counter() - t0
    n = cfg.ppo.num_steps_per_env
    steps = n * cfg.num_envs
    curves = run_iterations(runner, env, 1, ctx, ctx.checkpoint_path(), [], checkpoint_every=10 ** 9)  # warm-up
    yardstick.time(n)
    rows, physics, cpu = [], [], []
    for it in range(iterations):
        c0 = time.process_time()
        curves = run_iterations(runner, env, 2 + it, ctx, ctx.checkpoint_path(), curves, checkpoint_every=10 ** 9)
        iteration_cpu = time.process_time() - c0
        wall_s, physics_cpu = yardstick.time(n)
        rows.append(curves[-1])
        physics.append(steps / wall_s)
        cpu.append(physics_cpu / iteration_cpu)
    collect = [r["collect_steps_per_s"] for r in rows]
    whole = [r["steps_per_s"] for r in rows]
    load = os.getloadavg()[0]
    return {
        "num_envs": cfg.num_envs, "backend": env.backend_name, "device": env.sim_device,
        "policy_device": runner.device, "terrains": list(cfg.terrains), "symmetry": cfg.ppo.symmetry,
        "symmetry_fraction": cfg.ppo.symmetry_fraction, "num_learning_epochs": cfg.ppo.num_learning_epochs,
        "mixed_precision": bool(train_cfg["algorithm"]["use_mixed_precision"]), "threads": threads,
        "leg_capsules": env.cfg.leg_capsules,
        "physics_threads": env.cfg.nthread, "iterations": iterations, "steps_per_iteration": steps,
        "collect_steps_per_s": round(float(np.median(collect)), 1),
        "iteration_steps_per_s": round(float(np.median(whole)), 1),
        "physics_steps_per_s": round(float(np.median(physics)), 1),
        "ratio": round(float(np.median(whole)) / float(np.median(collect)), 3),
        "update_s": round(steps / float(np.median(whole)) - steps / float(np.median(collect)), 3),
        # per round, iteration and physics back to back: the same load on both
        "iteration_to_physics": _spread([w / p for w, p in zip(whole, physics)]),
        "collect_to_physics": _spread([c / p for c, p in zip(collect, physics)]),
        "iteration_to_physics_cpu": _spread(cpu),
        "build_s": round(build_s, 2),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "cpu_model": cpu_model(), "cpus": os.cpu_count(), "load_1m": round(load, 2),
        **({"gpu": torch.cuda.get_device_name(0)} if runner.device == "cuda" else {}),
    }
