"""Env configuration: one frozen pydantic tree, so a stage's config hash covers every simulation setting."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

from sim.layout import CRITIC_OBS, EXPERT_OBS, GROUPS
from sim.rewards import PAPER_REWARDS


class FrozenModel(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class RewardConfig(FrozenModel):
    # Table 2's weights, as each term's definition records them (sim/rewards.py, `@term`); overriding one keeps the rest
    weights: dict[str, float] = Field(default_factory=lambda: dict(PAPER_REWARDS))
    scale_by_dt: bool = True  # legged_gym convention: a weight is per second of simulated time
    tracking_window_s: float = 1.0  # the 1{t* < 1} of Table 2
    # the 0.5 of Table 2's `track_position`, 1 - 0.5 |r - r*|: steeper, standing 0.3 m from the target earns less
    track_position_slope: float = Field(0.5, gt=0)
    feet_force_threshold: float = 700.0
    dont_wait_speed: float = 0.2
    # Table 2 charges standing still everywhere, at the target too, where `stand_at_target` asks the robot to stand.
    # False exempts S_L = 1 (Rudin et al. 2022's stall penalty applies only away from the target). Measured worse: a
    # climb-down expert continued so stopped 0.9 m short (experiments/nine_experts/stand.yaml)
    dont_wait_at_target: bool = True
    target_speed: float = Field(0.8, gt=0)  # m/s of `velocity_to_target`: the course speed that sizes t*
    velocity_sigma: float = Field(0.5, gt=0)  # m/s, its kernel width (legged_gym's sqrt(0.25))
    # within this distance of the target the reference speed of `velocity_to_target` falls linearly towards 0; None:
    # full speed up to the success radius, where it drops to 0 (the experts then braked early and stood 0.3 m short)
    brake_distance: float | None = Field(None, gt=0)
    # Rudin et al. 2022 drop the exploration terms once the task is half solved: their weight fades linearly to 0
    # as the running success rate rises to this value, and never comes back (a falling rate on harder rows must not
    # re-bias the policy). None keeps them constant.
    exploration_fade_success: float | None = Field(0.5, gt=0, le=1)
    # The regularizers (rewards.REGULARIZERS: motion-quality penalties) start at this fraction of their weight and
    # reach it along the same fade: an untrained policy's flailing otherwise costs more than any progress earns.
    penalty_start_scale: float = Field(1.0, ge=0, le=1)
    # legged_gym's `only_positive_rewards`: clip each step's total at 0 before adding the termination term, so an
    # untrained policy that flails (and flips) is not taught that ending the episode early is the best it can do.
    only_positive: bool = False
    # terms added after that clip (legged_gym adds the termination penalty there). A task penalty inside the clip
    # vanishes whenever the clipped total is 0: `dont_wait` then costs a robot that stands short of the target
    # nothing until the final second (a walk expert learnt to stop 0.8 m short).
    unclipped: tuple[str, ...] = ("termination",)

    @field_validator("unclipped")
    @classmethod
    def _known_unclipped(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if unknown := sorted(set(v) - set(PAPER_REWARDS)):
            raise ValueError(f"unclipped: unknown reward terms {unknown}; known: {sorted(PAPER_REWARDS)}")
        return v

    @field_validator("weights")
    @classmethod
    def _known(cls, v: dict[str, float]) -> dict[str, float]:
        unknown = set(v) - set(PAPER_REWARDS)
        if unknown:
            raise ValueError(f"unknown reward terms {sorted(unknown)}; known: {sorted(PAPER_REWARDS)}")
        return {**PAPER_REWARDS, **v}  # override a term, keep the others; 0 switches a term off


class DomainRandomization(FrozenModel):
    friction_range: tuple[float, float] = (0.5, 1.25)
    added_mass_range: tuple[float, float] = (-3.0, 5.0)  # kg on the base
    motor_strength_range: tuple[float, float] = (0.9, 1.1)  # scales PD gains, i.e. the torque
    push_interval_s: float = 8.0
    push_velocity: float = 0.5  # m/s, max xy velocity kick
    joint_pos_reset_noise: float = 0.1  # rad, uniform around the default pose
    camera_delay_range_s: tuple[float, float] = (0.0, 0.04)
    enabled: bool = True


class ObsNoise(FrozenModel):
    """Uniform noise half-widths per proprio segment (legged_gym's scales), and elevation-map noise."""

    base_lin_vel: float = 0.1
    base_ang_vel: float = 0.2
    projected_gravity: float = 0.05
    joint_pos: float = 0.01
    joint_vel: float = 1.5
    elevation: float = 0.05
    enabled: bool = True


class DepthNoiseConfig(FrozenModel):
    """The depth noise model (`sim.sensors.noise`): the five sim steps and the real-image path (exported with a
    student policy)."""

    # 1) clip: depth beyond max_depth, below min_depth (too close for stereo) or missing reads max_depth
    clip: bool = True
    min_depth: float = Field(0.15, ge=0.0)
    max_depth: float = Field(2.0, gt=0.0)
    # 2) edge noise around depth discontinuities
    edge_noise: bool = True
    edge_threshold: float = Field(0.15, gt=0.0)  # m per pixel of Sobel gradient magnitude (Sobel / 8)
    edge_width_px: int = Field(1, ge=0)  # edge mask dilated by this many pixels
    edge_empty_prob: float = Field(0.35, ge=0.0, le=1.0)  # edge pixel -> empty
    edge_shuffle_prob: float = Field(0.35, ge=0.0, le=1.0)  # edge pixel -> copy of a random neighbour
    edge_shuffle_radius_px: int = Field(1, ge=1)
    # 3) holes where slowly evolving Perlin noise exceeds a threshold (in sigmas, drawn per env/camera at reset)
    holes: bool = True
    hole_cell_px: float = Field(8.0, gt=0.0)  # Perlin lattice spacing: size of a hole blob
    hole_speed: float = Field(0.03, ge=0.0)  # lattice time units per frame (15 Hz -> a new pattern every ~2 s)
    hole_threshold_range: tuple[float, float] = (1.3, 3.0)  # 1.3 sigma ~ 10 % of pixels, 3 sigma ~ none
    # 4) stereo blind spot: leftmost k columns empty, k drawn per env/camera at reset
    blind_spot: bool = True
    blind_spot_cols_range: tuple[int, int] = (1, 5)
    # 5) Gaussian blur, the same kernel for sim and real images
    blur: bool = True
    blur_ksize: int = Field(3, ge=1)
    blur_sigma: float = Field(1.0, gt=0.0)
    # real-image path: downsample to image_hw plus the crop, then crop (top, bottom, left, right) pixels away
    image_hw: tuple[int, int] = (32, 48)
    real_crop_px: tuple[int, int, int, int] = (0, 0, 0, 0)

    @model_validator(mode="after")
    def _check(self) -> "DepthNoiseConfig":
        if self.min_depth >= self.max_depth:
            raise ValueError(f"min_depth ({self.min_depth}) must be < max_depth ({self.max_depth})")
        if self.edge_empty_prob + self.edge_shuffle_prob > 1.0:
            raise ValueError("edge_empty_prob + edge_shuffle_prob must be <= 1")
        for name in ("hole_threshold_range", "blind_spot_cols_range"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"{name}: low {lo} > high {hi}")
        if self.blind_spot_cols_range[0] < 0 or self.blind_spot_cols_range[1] > self.image_hw[1]:
            raise ValueError(f"blind_spot_cols_range must lie in [0, {self.image_hw[1]}]")
        if self.blur_ksize % 2 == 0:
            raise ValueError(f"blur_ksize must be odd, got {self.blur_ksize}")
        if min(self.image_hw) < 1 or min(self.real_crop_px) < 0:
            raise ValueError("image_hw must be positive and real_crop_px non-negative")
        return self

    def real_params(self) -> dict:
        """What a deployment needs to reproduce `process_real` (export alongside the policy)."""
        return self.model_dump(include={"min_depth", "max_depth", "clip", "blur", "blur_ksize", "blur_sigma",
                                        "image_hw", "real_crop_px"})


# EnvConfig's checks travel with their fields' types, so a partial EnvConfig made from its fields (a stage's `env:`,
# stages.settings.EnvOverrides) checks them the same way
def _known_groups(v: tuple[str, ...]) -> tuple[str, ...]:
    unknown = set(v) - set(GROUPS)
    if unknown:
        raise ValueError(f"unknown observation groups {sorted(unknown)}; known: {sorted(GROUPS)}")
    return v


def _difficulty(v: tuple[float, float]) -> tuple[float, float]:
    if not 0.0 <= v[0] <= v[1] <= 1.0:
        raise ValueError(f"difficulty_range must satisfy 0 <= lo <= hi <= 1, got {v}")
    return v


def _ranges(v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    for name, (lo, hi) in v.items():
        if not 0.0 <= lo <= hi <= 1.0:
            raise ValueError(f"difficulty_ranges.{name} must satisfy 0 <= lo <= hi <= 1, got {(lo, hi)}")
    return v


# Tiles of one world, rows x columns: a tile holds ~2 MB of height field, triangle mesh and MuJoCo height field, and
# more in Embree's BVH, so 100 x 100 tiles take tens of GB; the pipelines use 10 rows.
MAX_GRID = 100
GRID_BOUND = "at most 100 (memory: a tile holds a few MB of height field, mesh and ray-cast BVH)"


class EnvConfig(FrozenModel):
    num_envs: int = Field(64, ge=1)
    terrains: dict[str, float] = Field(default_factory=lambda: {"walk": 1.0})
    num_rows: int = Field(5, ge=1, le=MAX_GRID, description="difficulty levels of the curriculum; " + GRID_BOUND)
    num_cols: int | None = Field(None, ge=1, le=MAX_GRID, description="columns of tiles (default: one per terrain); "
                                 + GRID_BOUND)
    difficulty_range: Annotated[tuple[float, float], AfterValidator(_difficulty)] = (0.0, 1.0)
    difficulty_ranges: Annotated[dict[str, tuple[float, float]], AfterValidator(_ranges)] = Field(
        default_factory=dict, description="a terrain's own (first row, last row) difficulty; others: difficulty_range. "
        "Names of terrains not in the world are ignored, so a pipeline's defaults can hold every terrain's")
    initial_max_row: int = Field(0, ge=0, description="robots start on rows [0, initial_max_row]")
    curriculum: bool = True
    obs_groups: Annotated[tuple[str, ...], AfterValidator(_known_groups)] = tuple(
        dict.fromkeys(EXPERT_OBS + CRITIC_OBS + ("terrain_id",)))
    decimation: int = 4
    # ANYmal-D's joint PD (legged_gym's 80 / 2 by default). Stiffer gains keep an untrained, flailing policy on its
    # feet far more often (150 / 4: 5x fewer falls under random actions), which matters at small sample budgets.
    pd_stiffness: float = Field(80.0, gt=0)
    pd_damping: float = Field(2.0, ge=0)
    leg_capsules: bool = Field(True, description="the thigh and shank capsules collide with the terrain; false: only "
                               "the sphere feet and knees (and the base) do: ~1.14x faster physics, but the committed "
                               "experts, trained with the capsules, succeed far less under it (docs/results.md)")
    episode_margin_s: float = 1.0  # episode = goal time t* + margin, so the final-second reward can be earned
    termination_tilt_deg: float = 135.0
    joint_velocity_termination: bool = True
    rewards: RewardConfig = Field(default_factory=RewardConfig)
    randomization: DomainRandomization = Field(default_factory=DomainRandomization)
    noise: ObsNoise = Field(default_factory=ObsNoise)
    depth_noise: DepthNoiseConfig = Field(default_factory=DepthNoiseConfig)
    depth_rate_hz: float = 15.0
    # pitch (deg, positive looks down) of named depth cameras instead of the robot's mounts, e.g. {front_lower: 75}
    camera_pitch_deg: dict[str, float] = Field(default_factory=dict)
    nthread: int = Field(0, ge=0, description="MuJoCo batch threads; 0 = all cores")
    # physics: batch (mujoco.batch on CPU threads) or warp (MuJoCo Warp, the `gpu` extra); device auto takes warp on
    # a CUDA GPU when there is one (sim.backend.resolve_backend). Their floats differ, so both are in the content key.
    backend: Literal["batch", "warp"] = "batch"
    device: Literal["cpu", "cuda", "auto"] = "cpu"
    seed: int = 0
