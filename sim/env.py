"""ParkourEnv: rsl_rl's VecEnv over N robots on one MuJoCo world.

One step: actions -> joint targets (scale * a + default) -> PD actuators for `decimation` substeps of 5 ms ->
terminations, Table-2 rewards, success S_L at episode end, curriculum, resets -> observation groups.

Everything per step runs in torch on the physics' device (float64 on the CPU, as MuJoCo's; float32 on CUDA): the
backend's state arrives as tensors there, and only what moves the curriculum and the logs (the ended episodes' ids
and outcomes, the term means in one read) comes to the host. A reset draws its tasks and poses on the host, from the
env's one numpy generator, so a seed gives the same episodes on every device.
"""

from __future__ import annotations

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from sim import rewards as reward_terms
from sim.backend import State, make_backend, resolve_backend
from sim.config import EnvConfig
from sim.math import mat_yaw, yaw_quat
from sim.model import build_model
from sim.observations import ObservationBuilder, TaskView
from sim.robot import RobotSpec, anymal_d
from sim.task import Curriculum, allocate_columns, success


# The env updates its buffers in place; made under a caller's inference_mode they would be inference tensors, which
# refuse in-place updates outside it (an evaluation steps in inference mode and resets outside).
_normal_tensors = torch.inference_mode(False)


class ParkourEnv(VecEnv):
    def __init__(self, cfg: EnvConfig, robot: RobotSpec | None = None):
        from sim.world import World, WorldConfig

        self.cfg = cfg
        if robot is not None and not cfg.leg_capsules:
            raise ValueError("env.leg_capsules: false selects anymal_d's collision model; a given robot brings its own")
        self.robot = robot or anymal_d(cfg.pd_stiffness, cfg.pd_damping, leg_capsules=cfg.leg_capsules)
        self.rng = np.random.default_rng(cfg.seed)
        self.world = World.build(WorldConfig(terrains=cfg.terrains, num_rows=cfg.num_rows, num_cols=cfg.num_cols,
                                             difficulty_range=cfg.difficulty_range,
                                             difficulty_ranges=cfg.difficulty_ranges, seed=cfg.seed), self.rng)
        model, index = build_model(self.robot, self.world.add_to)
        self.num_envs, self.num_actions = cfg.num_envs, len(self.robot.joint_names)
        self.backend_name, self.sim_device = resolve_backend(cfg.backend, cfg.device)
        self.device = self.sim_device  # rsl_rl's VecEnv.device: where the env takes actions and returns its tensors
        self.backend = make_backend(self.backend_name, self.sim_device, model, index, self.robot, cfg.num_envs,
                                    nthread=cfg.nthread)
        self.dt = cfg.decimation * model.opt.timestep
        self.default_pose = self.robot.default_pose()
        # what an action means physically: a policy trained on another robot variant, gains or scale is refused
        # (models_io); a given spec is its own robot
        self.actuation = {"robot": cfg.robot if robot is None else self.robot.name,
                          "pd_stiffness": self.robot.stiffness, "pd_damping": self.robot.damping,
                          "action_scale": self.robot.action_scale}
        self._randomize()

        fractions = np.array([cfg.terrains[n] for n in self.world.terrain_names])
        per_col = fractions[self.world.col_terrain] / np.bincount(self.world.col_terrain)[self.world.col_terrain]
        self.curriculum = Curriculum(self.num_envs, self.world.num_rows, allocate_columns(self.num_envs, per_col),
                                     cfg.initial_max_row, cfg.curriculum, self.rng)
        self.terrain_of_env = self.world.col_terrain[self.curriculum.cols]
        self.course_plan = None  # ids -> (rows, cols, lanes) of their next episodes; None: curriculum + random pair

        self._make_sensors()
        self._make_buffers()
        self.push_steps = max(1, int(round(cfg.randomization.push_interval_s / self.dt)))
        self.common_step = 0
        self.nan_reset_count: torch.Tensor | int = 0  # a 0-d tensor on the device once stepped
        self.nan_action_count: torch.Tensor | int = 0  # actions that were NaN or infinite, counted in nan_resets too
        self.success_mean = 0.0  # running S_L over recent episodes (horizon: a few hundred episodes)
        self.shaping_progress = 0.0  # 0 -> 1 as the task gets solved: see RewardConfig.exploration_fade_success
        self._reset_envs(np.arange(self.num_envs))
        self._state = self.backend.state()
        self.max_episode_length = int(self.time_limit.max())
        self._obs = self._observe(self._state)

    # --- VecEnv ---
    def get_observations(self) -> TensorDict:
        return self._obs

    @_normal_tensors
    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        a, bad_action = self._apply_actions(actions)
        prev = self._state
        self.backend.step(self.cfg.decimation)
        state = self.backend.state()
        self.episode_length_buf += 1
        steps = self.episode_length_buf

        nan = self.backend.nan_resets | bad_action
        heading = mat_yaw(state.rot)
        at_target = success(state.base_pos[:, :2], heading, self.target_pos[:, :2], self.target_heading)
        terminated, timeouts = self._episode_ends(state, steps, nan)
        reward, terms = self._reward(state, prev, heading, steps, at_target, terminated)
        reward = reward.masked_fill(nan, 0.0)
        self.last_action = a.float()

        done = terminated | timeouts | nan
        ended_t = done.nonzero().squeeze(1)
        # the step's one read on the host: the ended episodes' ids and outcomes move the curriculum and the resets
        ended, won = torch.stack([ended_t, (timeouts & at_target)[ended_t].long()]).cpu().numpy()
        won = won.astype(bool)
        log = self._step_log(terms, ended, won, terminated, nan, bad_action)
        if ended.size:
            self._reset_envs(ended)
            state = self.backend.state()
        self._state = state
        self._obs = self._observe(state)
        extras = {"time_outs": timeouts, "log": log,
                  "episode_end": {"ids": ended, "success": won, "terrain": self.terrain_of_env[ended],
                                  "row": self.curriculum.rows[ended]}}
        return self._obs, reward.float(), done, extras

    @_normal_tensors
    def _make_buffers(self) -> None:
        """Per-env targets, actions, goals and clocks as tensors on the physics' device."""
        n, dev = self.num_envs, self.sim_device
        self.dtype = torch.float64 if dev == "cpu" else torch.float32
        self.device_pose = torch.as_tensor(self.default_pose, dtype=self.dtype, device=dev)  # default_pose there
        self.targets = self.device_pose.repeat(n, 1)
        self.prev_targets = self.targets.clone()
        self.last_action = torch.zeros((n, self.num_actions), dtype=torch.float32, device=dev)
        self.target_pos = torch.zeros((n, 3), dtype=self.dtype, device=dev)
        self.target_heading = torch.zeros(n, dtype=self.dtype, device=dev)
        self.time_limit = torch.ones(n, dtype=torch.long, device=dev)
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        self.terrain_id = torch.as_tensor(self.terrain_of_env, dtype=torch.float32, device=dev).reshape(n, 1)

    def _tensor(self, x: np.ndarray, dtype: torch.dtype | None = None) -> torch.Tensor:
        """Host values (a reset's draws) on the env's device."""
        return torch.as_tensor(x, dtype=dtype or self.dtype, device=self.sim_device)

    def _time_left(self, steps: torch.Tensor) -> torch.Tensor:
        """t*: seconds to the goal time, the margin left out."""
        return (self.time_limit - steps).to(self.dtype) * self.dt - self.cfg.episode_margin_s

    def _apply_actions(self, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(clipped actions, envs whose action was not finite): PD targets set, and the periodic push applied."""
        a = actions.detach().to(self.sim_device, self.dtype).clamp(-100.0, 100.0)
        # A non-finite action would poison the physics and the reward: the env holds the pose and resets it.
        bad_action = ~torch.isfinite(a).all(1)
        a = a.masked_fill(bad_action[:, None], 0.0)
        self.prev_targets = self.targets
        self.targets = self.device_pose + self.robot.action_scale * a
        self.backend.set_targets(self.targets)
        self.common_step += 1
        if self.cfg.randomization.enabled and self.common_step % self.push_steps == 0:
            kick = self.rng.uniform(-1, 1, size=(self.num_envs, 2)) * self.cfg.randomization.push_velocity
            self.backend.apply_push(np.arange(self.num_envs), kick)
        return a, bad_action

    def _episode_ends(self, state, steps: torch.Tensor, nan: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(terminated: tilted past the limit, joints too fast, fallen off the world; timed out); a NaN reset is
        neither."""
        cfg = self.cfg
        tilt = torch.rad2deg(torch.arccos((-state.gravity_b[:, 2]).clamp(-1.0, 1.0)))
        terminated = tilt > cfg.termination_tilt_deg
        if cfg.joint_velocity_termination:
            terminated |= (state.joint_vel.abs() > self.robot.velocity_limit).any(1)
        terminated |= state.base_pos[:, 2] < -5.0  # fell off the world
        terminated &= ~nan
        return terminated, (steps >= self.time_limit) & ~terminated & ~nan

    def _reward(self, state, prev, heading, steps, at_target, terminated) -> tuple[torch.Tensor, dict]:
        """Table 2's reward of this step (sim/rewards.py) and its terms."""
        return reward_terms.compute(reward_terms.RewardInputs(
            state=state, prev=prev, targets=self.targets, prev_targets=self.prev_targets, target_pos=self.target_pos,
            target_heading=self.target_heading, heading=heading, time_left=self._time_left(steps),
            at_target=at_target, terminated=terminated, dt=self.dt, default_pose=self.device_pose,
            velocity_limit=self.robot.velocity_limit, effort_limit=self.robot.effort_limit, cfg=self.cfg.rewards,
            shaping_progress=self.shaping_progress))

    def _step_log(self, terms: dict, ended: np.ndarray, won: np.ndarray, terminated: torch.Tensor,
                  nan: torch.Tensor, bad_action: torch.Tensor) -> dict:
        """The step's log (reward terms, success per terrain, curriculum, NaN counts); the ended episodes move the
        curriculum and the success average first. `won`: the ended ones that timed out at the target (S_L at the
        episode's end)."""
        real = lambda x: x.to(self.dtype)  # noqa: E731
        counts = [real(terminated).mean(), real(nan).sum(), real(bad_action).sum()]
        # 0-d tensors on the env's device: the consumer sums them there and reads them once an iteration
        *means, termination_rate, nans, bad = torch.stack([real(v).mean() for v in terms.values()] + counts).unbind()
        log = {f"/reward/{k}": m for k, m in zip(terms, means)}
        if ended.size:
            for t, name in enumerate(self.world.terrain_names):
                mine = self.terrain_of_env[ended] == t
                if mine.any():
                    log[f"/success/{name}"] = torch.from_numpy(won[mine].astype(np.float32))
            self.curriculum.update(ended, won)
            self._track_success(won)
            log["/curriculum/mean_row"] = float(self.curriculum.rows.mean())
        self.nan_reset_count = self.nan_reset_count + nans
        self.nan_action_count = self.nan_action_count + bad
        log["/sim/nan_resets"] = self.nan_reset_count
        log["/sim/nan_actions"] = self.nan_action_count
        log["/episode/termination_rate"] = termination_rate
        log["/episode/success_mean"] = self.success_mean
        log["/curriculum/shaping_progress"] = self.shaping_progress
        return log

    # --- internals ---
    def _track_success(self, won: np.ndarray) -> None:
        keep = (1.0 - 1.0 / max(self.num_envs, 200)) ** won.size  # per-episode EMA, whatever the batch size
        self.success_mean = keep * self.success_mean + (1.0 - keep) * float(won.mean())
        fade = self.cfg.rewards.exploration_fade_success
        if fade is not None:
            self.shaping_progress = max(self.shaping_progress, min(1.0, self.success_mean / fade))

    def _randomize(self) -> None:
        dr, n = self.cfg.randomization, self.num_envs
        if not dr.enabled:
            return
        self.backend.randomize(friction=self.rng.uniform(*dr.friction_range, size=n),
                               added_mass=self.rng.uniform(*dr.added_mass_range, size=n),
                               motor_strength=self.rng.uniform(*dr.motor_strength_range, size=n))

    def _on_device(self) -> bool:
        """Whether the scan, the depth cameras and the per-step observation noise run on the physics' device (Warp
        rays, torch schedule, noise and generator) instead of the host (Embree, numpy): on a GPU, so no image or
        draw crosses per step."""
        return self.sim_device != "cpu"

    def _make_sensors(self) -> None:
        groups = self.cfg.obs_groups
        scan = depth = None
        on_device = self._on_device()
        if "scan" in groups or "depth" in groups:
            if on_device:
                from sim.sensors.warp_raycast import WarpRayCaster

                caster = WarpRayCaster(self.world.mesh, device=self.sim_device)
            else:
                from sim.sensors.raycast import RayCaster

                caster = RayCaster(self.world.mesh)
            if "scan" in groups:
                from sim.sensors.scan import LidarScan

                scan = LidarScan(caster)
            if "depth" in groups:
                depth = self._depth_stream(caster, on_device)
        self.depth = depth
        # per-step draws on the device (a GPU): a torch generator seeded from the config, not the host's numpy one
        draws = torch.Generator(device=self.sim_device).manual_seed(self.cfg.seed) if on_device else None
        self.observations = ObservationBuilder(groups, self.world.heights, scan=scan, depth=depth,
                                               noise=self.cfg.noise, rng=self.rng, generator=draws)

    def _depth_stream(self, caster, on_device: bool):
        from sim.robot import CameraMount
        from sim.sensors.depth import DepthCameras

        pitch = self.cfg.camera_pitch_deg
        if unknown := sorted(set(pitch) - {c.name for c in self.robot.cameras}):
            raise ValueError(f"env.camera_pitch_deg: {unknown} are not cameras of {self.robot.name}; it has "
                             f"{[c.name for c in self.robot.cameras]}")
        mounts = [CameraMount(name=c.name, position=c.position, pitch_deg=pitch.get(c.name, c.pitch_deg),
                              yaw_deg=c.yaw_deg) for c in self.robot.cameras]
        cams = DepthCameras(caster, mounts)
        timing = dict(policy_dt=self.dt, rate_hz=self.cfg.depth_rate_hz,
                      delay_range_s=self.cfg.randomization.camera_delay_range_s, rng=self.rng)
        if on_device:
            from sim.sensors.noise_torch import DeviceDepthNoise
            from sim.sensors.stream_torch import DeviceDepthStream

            frames = torch.Generator(device=self.sim_device).manual_seed(self.cfg.seed + 1)  # per-frame draws
            noise = DeviceDepthNoise(self.cfg.depth_noise, self.num_envs, len(mounts), self.rng, frames)
            return DeviceDepthStream(cams, noise, self.num_envs, self.sim_device, **timing)
        from sim.sensors.noise import DepthNoiseModel
        from sim.sensors.stream import DepthStream

        noise = DepthNoiseModel(self.cfg.depth_noise, self.num_envs, len(mounts), self.rng)
        return DepthStream(cams, noise, self.num_envs, **timing)

    @_normal_tensors
    def _reset_envs(self, ids: np.ndarray) -> None:
        lanes = None
        if self.course_plan is not None:  # the evaluation's: which tile and spawn/goal pair each new episode gets
            rows, cols, lanes = self.course_plan(ids)
            self.curriculum.rows[ids], self.curriculum.cols[ids] = rows, cols
        rows, cols = self.curriculum.rows[ids], self.curriculum.cols[ids]
        task = self.world.sample_tasks(rows, cols, self.rng, lanes)
        base = task.spawn_pos.copy()
        base[:, 2] += self.robot.nominal_base_height + 0.05
        noise = self.cfg.randomization.joint_pos_reset_noise if self.cfg.randomization.enabled else 0.0
        joints = self.default_pose + self.rng.uniform(-noise, noise, size=(ids.size, self.num_actions))
        quat = yaw_quat(task.spawn_yaw)
        self.backend.reset(ids, base, quat, joints)
        at, joints = self._tensor(ids, torch.long), self._tensor(joints)
        self.target_pos[at] = self._tensor(task.goal_pos)
        self.target_heading[at] = self._tensor(task.goal_heading)
        limit = np.ceil((task.goal_time + self.cfg.episode_margin_s) / self.dt).astype(np.int64)
        self.time_limit[at] = self._tensor(limit, torch.long)
        self.episode_length_buf[at] = 0
        self.targets[at] = joints
        self.prev_targets[at] = joints
        self.last_action[at] = 0.0
        if self.depth is not None:  # the reset poses are known: no need for a full state read of every env
            self.depth.reset(ids, base, quat)

    def _observe(self, state: State) -> TensorDict:
        task = TaskView(target_pos=self.target_pos, target_heading=self.target_heading, heading=mat_yaw(state.rot),
                        time_left=self._time_left(self.episode_length_buf), terrain_id=self.terrain_id)
        images = None
        if self.depth is not None:
            pose = (state.base_pos, state.base_quat)
            images, changed = self.depth.step(*(pose if self.depth.on_device else (p.cpu().numpy() for p in pose)))
            self.observations.depth_changed = changed
        return self.observations.build(state, task, self.device_pose, self.last_action, images)

    # --- helpers for stages and tests ---
    def set_rows(self, rows: np.ndarray | int) -> None:
        """Place every env on given curriculum rows (evaluation at a fixed difficulty) and reset them all."""
        self.curriculum.set_rows(np.broadcast_to(rows, (self.num_envs,)))
        self.reset()

    @_normal_tensors
    def desynchronize(self) -> None:
        """Start every env at a random point of its first episode (rsl_rl's `init_at_random_ep_len`): otherwise all
        episodes run in lockstep and each PPO batch holds one phase of the episode only (all starts, then all
        final-second rewards), which the critic and the policy fit in turn instead of learning the task."""
        start = (self.rng.random(self.num_envs) * self.time_limit.cpu().numpy()).astype(np.int64)
        self.episode_length_buf[:] = self._tensor(start, torch.long)
        self._obs = self._observe(self._state)

    def training_state(self) -> dict:
        """What a resumed training run needs besides the policy: curriculum rows and the shaping progress."""
        return {"rows": self.curriculum.rows.tolist(), "success_mean": self.success_mean,
                "shaping_progress": self.shaping_progress}

    def load_training_state(self, state: dict) -> None:
        rows = np.asarray(state["rows"], dtype=np.int64)
        if rows.shape == (self.num_envs,):  # a different env count keeps the fresh curriculum
            self.curriculum.set_rows(np.clip(rows, 0, self.world.num_rows - 1))
        self.success_mean = float(state["success_mean"])
        self.shaping_progress = float(state["shaping_progress"])
        self.reset()
        self.desynchronize()

    @_normal_tensors
    def reset(self) -> TensorDict:
        self._reset_envs(np.arange(self.num_envs))
        self._state = self.backend.state()
        self._obs = self._observe(self._state)
        return self._obs
