"""Env configuration: one frozen pydantic tree, so a stage's config hash covers every simulation setting."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, create_model, field_validator, model_validator

from sim.layout import CRITIC_OBS, EXPERT_OBS, GROUPS
from sim.rewards import PAPER_REWARDS, PARAMS
from sim.robot import ANYMAL_D
from sim.variants import ROBOT_FIELD, variant_of, with_variant


class FrozenModel(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


# the reward terms' parameters, each declared beside its term (sim/rewards.py, `@term(params=...)`)
_TermParams = create_model("_TermParams", __base__=FrozenModel, **{
    name: (p.field_type(), Field(p.default, description=p.description, **p.bounds())) for name, p in PARAMS.items()})


class RewardConfig(_TermParams):
    """Table 2's reward terms (sim/rewards.py), their parameters (declared with each term) and the shaping for
    small sample budgets, all off by default."""

    weights: dict[str, float] = Field(default_factory=lambda: dict(PAPER_REWARDS), description="term -> weight; "
                                      "Table 2's as each term's definition records them (sim/rewards.py, `@term`). "
                                      "Overriding one keeps the rest; 0 switches a term off")
    scale_by_dt: bool = Field(True, description="a weight is per second of simulated time (legged_gym's convention)")
    exploration_fade_success: float | None = Field(0.5, gt=0, le=1, description="the exploration terms' weight "
                                                   "fades linearly to 0 as the running success rate rises to this, "
                                                   "and never comes back (Rudin et al. 2022 drop them once the task "
                                                   "is half solved; a falling rate on harder rows must not re-bias "
                                                   "the policy); null keeps them constant")
    penalty_start_scale: float = Field(1.0, ge=0, le=1, description="the regularizers (rewards.REGULARIZERS: "
                                       "motion-quality penalties) start at this fraction of their weight and reach it "
                                       "along the same fade: an untrained policy's flailing otherwise costs more "
                                       "than any progress earns")
    only_positive: bool = Field(False, description="legged_gym's `only_positive_rewards`: clip each step's total at "
                                "0 before adding the `unclipped` terms, so an untrained policy that flails (and "
                                "flips) is not taught that ending the episode early is the best it can do")
    unclipped: tuple[str, ...] = Field(("termination",), description="terms added after the `only_positive` clip "
                                       "(legged_gym adds the termination penalty there). A task penalty inside the "
                                       "clip vanishes whenever the clipped total is 0: `dont_wait` then costs a robot "
                                       "standing short of the target nothing until the final second (a walk expert "
                                       "learnt to stop 0.8 m short)")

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
    """Per-env physics drawn at reset (legged_gym's ranges), so a policy does not learn one simulator's exact robot."""

    friction_range: tuple[float, float] = Field((0.5, 1.25), description="ground friction coefficient")
    added_mass_range: tuple[float, float] = Field((-3.0, 5.0), description="kg added to the base (a payload)")
    motor_strength_range: tuple[float, float] = Field((0.9, 1.1), description="factor on the PD gains, i.e. on the "
                                                      "torque")
    push_interval_s: float = Field(8.0, description="s between pushes")
    push_velocity: float = Field(0.5, description="m/s: the largest xy velocity kick of a push")
    joint_pos_reset_noise: float = Field(0.1, description="rad, uniform around the default pose at reset")
    camera_delay_range_s: tuple[float, float] = Field((0.0, 0.04), description="s of depth-image latency, drawn per "
                                                      "env (a real camera's frames arrive late)")
    enabled: bool = Field(True, description="false: every env gets the nominal robot and no pushes")


class ObsNoise(FrozenModel):
    """Uniform noise half-widths per proprio segment (legged_gym's scales), and elevation-map noise."""

    base_lin_vel: float = Field(0.1, description="m/s")
    base_ang_vel: float = Field(0.2, description="rad/s")
    projected_gravity: float = Field(0.05, description="on the unit gravity vector in the base frame")
    joint_pos: float = Field(0.01, description="rad")
    joint_vel: float = Field(1.5, description="rad/s")
    elevation: float = Field(0.05, description="m on each elevation-map height")
    enabled: bool = Field(True, description="false: noise-free observations")


class DepthNoiseConfig(FrozenModel):
    """The depth noise model (`sim.sensors.noise`): the five sim steps and the real-image path (exported with a
    student policy)."""

    clip: bool = Field(True, description="step 1: depth beyond max_depth, below min_depth or missing reads "
                       "max_depth")
    min_depth: float = Field(0.15, ge=0.0, description="m: nearer is too close for stereo")
    max_depth: float = Field(2.0, gt=0.0, description="m: the depth range the student sees")
    edge_noise: bool = Field(True, description="step 2: noise around depth discontinuities, where stereo fails")
    edge_threshold: float = Field(0.15, gt=0.0, description="m per pixel of Sobel gradient magnitude (Sobel / 8) "
                                  "that makes an edge")
    edge_width_px: int = Field(1, ge=0, description="the edge mask dilated by this many pixels")
    edge_empty_prob: float = Field(0.35, ge=0.0, le=1.0, description="an edge pixel becomes empty")
    edge_shuffle_prob: float = Field(0.35, ge=0.0, le=1.0, description="an edge pixel becomes a copy of a random "
                                     "neighbour")
    edge_shuffle_radius_px: int = Field(1, ge=1, description="how far that neighbour may be")
    holes: bool = Field(True, description="step 3: holes where slowly evolving Perlin noise exceeds a threshold "
                        "(in sigmas, drawn per env and camera at reset)")
    hole_cell_px: float = Field(8.0, gt=0.0, description="Perlin lattice spacing: the size of a hole blob")
    hole_speed: float = Field(0.03, ge=0.0, description="lattice time units per frame (at 15 Hz a new pattern "
                              "every ~2 s)")
    hole_threshold_range: tuple[float, float] = Field((1.3, 3.0), description="sigmas: 1.3 leaves ~10 % of pixels "
                                                      "empty, 3 about none")
    blind_spot: bool = Field(True, description="step 4: the stereo blind spot, the leftmost k columns empty")
    blind_spot_cols_range: tuple[int, int] = Field((1, 5), description="k, drawn per env and camera at reset")
    blur: bool = Field(True, description="step 5: Gaussian blur, the same kernel for sim and real images")
    blur_ksize: int = Field(3, ge=1, description="kernel size in pixels (odd)")
    blur_sigma: float = Field(1.0, gt=0.0, description="kernel sigma in pixels")
    image_hw: tuple[int, int] = Field((32, 48), description="real-image path: the image is downsampled to this "
                                      "(height, width) plus the crop")
    real_crop_px: tuple[int, int, int, int] = Field((0, 0, 0, 0), description="real-image path: (top, bottom, left, "
                                                    "right) pixels cropped away after downsampling")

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
    """Everything the vectorised env (sim/env.py) simulates: world, robot, task, rewards, noise, physics backend."""

    num_envs: int = Field(64, ge=1, description="robots simulated in parallel")
    terrains: dict[str, float] = Field(default_factory=lambda: {"walk": 1.0}, description="terrain -> share of the "
                                       "world's columns (terrains/catalogue.py names them)")
    num_rows: int = Field(5, ge=1, le=MAX_GRID, description="difficulty levels of the curriculum; " + GRID_BOUND)
    num_cols: int | None = Field(None, ge=1, le=MAX_GRID, description="columns of tiles (default: one per terrain); "
                                 + GRID_BOUND)
    difficulty_range: Annotated[tuple[float, float], AfterValidator(_difficulty)] = Field(
        (0.0, 1.0), description="the difficulty of the first and the last row")
    difficulty_ranges: Annotated[dict[str, tuple[float, float]], AfterValidator(_ranges)] = Field(
        default_factory=dict, description="a terrain's own (first row, last row) difficulty; others: difficulty_range. "
        "Names of terrains not in the world are ignored, so a pipeline's defaults can hold every terrain's")
    initial_max_row: int = Field(0, ge=0, description="robots start on rows [0, initial_max_row]")
    curriculum: bool = Field(True, description="promote a robot a row on success, demote it on failure; false: "
                             "robots stay on rows drawn at reset")
    obs_groups: Annotated[tuple[str, ...], AfterValidator(_known_groups)] = Field(
        tuple(dict.fromkeys(EXPERT_OBS + CRITIC_OBS + ("terrain_id",))), description="observation groups computed "
        "(sim/layout.py); a group nobody reads costs time, depth most")
    decimation: int = Field(4, description="physics steps of 5 ms per policy step (4: 50 Hz control)")
    robot: str = Field(ANYMAL_D, description="the named robot variant (sim/robots.yaml): ANYmal D with the env "
                       "fields the variant fixes. Naming one sets those fields; unnamed, it is the variant the "
                       "fields' values are. Every policy records it, and a stage refuses a policy of another")
    pd_stiffness: float = Field(80.0, gt=0, description="joint PD stiffness, N m/rad (legged_gym's ANYmal D: 80). "
                                "Stiffer gains keep an untrained, flailing policy on its feet far more often, which "
                                "matters at small sample budgets (robot anymal_d_laptop)")
    pd_damping: float = Field(2.0, ge=0, description="joint PD damping, N m s/rad (legged_gym's: 2)")
    leg_capsules: bool = Field(True, description="the thigh and shank capsules collide with the terrain; false: only "
                               "the sphere feet and knees (and the base) do: ~1.14x faster physics, but experts "
                               "trained with the capsules succeed far less without them")
    episode_margin_s: float = Field(1.0, description="s: episode = goal time t* + margin, so the final-second reward "
                                    "can be earned")
    termination_tilt_deg: float = Field(135.0, description="deg of base tilt that ends an episode as a fall")
    joint_velocity_termination: bool = Field(True, description="Table 2: exceeding a joint's velocity limit ends the "
                                             "episode; false keeps it a penalty only")
    rewards: RewardConfig = Field(default_factory=RewardConfig, description="reward terms and shaping")
    randomization: DomainRandomization = Field(default_factory=DomainRandomization, description="per-env physics "
                                               "drawn at reset")
    noise: ObsNoise = Field(default_factory=ObsNoise, description="proprio and elevation-map noise")
    depth_noise: DepthNoiseConfig = Field(default_factory=DepthNoiseConfig, description="the depth images' noise "
                                          "model")
    depth_rate_hz: float = Field(15.0, description="depth frames per second (a D435 streams at 15-90 Hz; the policy "
                                 "holds the last frame between them)")
    camera_pitch_deg: dict[str, float] = Field(default_factory=dict, description="deg (positive looks down) of "
                                               "named depth cameras instead of the robot's mounts, e.g. "
                                               "{front_lower: 75}: for a policy trained with another aim")
    nthread: int = Field(0, ge=0, description="MuJoCo batch threads; 0 = all cores")
    backend: Literal["batch", "warp"] = Field("batch", description="physics: batch (mujoco.batch on CPU threads) or "
                                              "warp (MuJoCo Warp, the `gpu` extra). Their floats differ, so both are "
                                              "in the content key")
    device: Literal["cpu", "cuda", "auto"] = Field("cpu", description="auto takes warp on a CUDA GPU when there is "
                                                   "one (sim.backend.resolve_backend), else the backend on the CPU")
    seed: int = Field(0, description="seeds the world, the curriculum, the noise and the randomization")

    @model_validator(mode="before")
    @classmethod
    def _variant(cls, data: Any) -> Any:
        """A named variant's fixed fields filled in; the name always the variant the values are."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        if (name := data.pop(ROBOT_FIELD, None)) is not None:
            data = with_variant(data, name)
        return {**data, ROBOT_FIELD: variant_of(data)}
