"""Reward terms of the paper's Table 2, each a function of one step's `RewardInputs`, named as in the table.

Each term is one entry: the `@term` decorator records its name (the function's), its Table-2 weight, its group and
the tunable parameters it declares (`Param`s, each a field of `RewardConfig` under its own name, so YAML sets it as
`env: {rewards: {track_position_slope: 0.3}}`); a parameter several terms read is declared by one and named by the
others (`uses`). `TERMS`, `PAPER_REWARDS` (the default `rewards.weights`), `PARAMS` (`RewardConfig`'s parameter
fields) and the groups are read from those entries. The env multiplies each term by its weight (and dt, legged_gym's
convention) and logs every term separately. The terms run on the env's tensors (its device and dtype) through tensor
methods only: nothing here imports torch or MuJoCo, so `sim.config` can take the weights from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Literal

from sim.math import wrap_angle

if TYPE_CHECKING:
    from torch import Tensor

    from sim.backend import State
    from sim.config import RewardConfig

# task terms count in full; regularizers (motion quality) start at `penalty_start_scale` of their weight and grow to
# it as shaping fades; exploration terms fade out (RewardConfig)
Group = Literal["task", "regularizer", "exploration"]


@dataclass
class RewardInputs:
    state: State
    prev: State
    targets: Tensor  # q*_t, joint position targets
    prev_targets: Tensor
    target_pos: Tensor  # r*, world (N, 3)
    target_heading: Tensor  # psi*
    heading: Tensor  # psi
    time_left: Tensor  # t*
    at_target: Tensor  # S_L
    terminated: Tensor
    dt: float
    default_pose: Tensor
    velocity_limit: float
    effort_limit: float
    cfg: RewardConfig
    shaping_progress: float = 0.0  # 0 -> 1: exploration fades out, penalties come in (RewardConfig)


@dataclass(frozen=True)
class Param:
    """A term's tunable parameter: the `RewardConfig` field of the name it is declared under."""

    default: Any
    description: str  # the field's description (the generated config reference shows it)
    annotation: Any = None  # the field's type; None: the default's
    gt: float | None = None
    ge: float | None = None
    le: float | None = None

    def field_type(self) -> Any:
        return type(self.default) if self.annotation is None else self.annotation

    def bounds(self) -> dict[str, float]:
        return {k: v for k in ("gt", "ge", "le") if (v := getattr(self, k)) is not None}


@dataclass(frozen=True)
class Term:
    name: str
    func: Callable[[RewardInputs], Tensor]
    paper_weight: float  # Table 2's; 0 for a term that is not in it (off unless a config sets a weight)
    group: Group
    params: dict[str, Param]  # declared here
    uses: tuple[str, ...]  # declared by an earlier term


REGISTRY: dict[str, Term] = {}  # in definition order, which is the order the terms are summed in


def term(weight: float, group: Group = "task", params: dict[str, Param] | None = None,
         uses: tuple[str, ...] = ()) -> Callable[[Callable], Callable]:
    """Register the decorated function as a reward term named after it, with the parameters it declares and the
    earlier terms' parameters it reads."""
    if group not in ("task", "regularizer", "exploration"):
        raise ValueError(f"reward term group {group!r}: task, regularizer or exploration")
    params = dict(params or {})

    def register(func: Callable[[RewardInputs], Tensor]) -> Callable[[RewardInputs], Tensor]:
        name = func.__name__
        if name in REGISTRY:
            raise ValueError(f"reward term {name!r} is defined twice")
        owner = {p: e.name for e in REGISTRY.values() for p in e.params}
        if twice := sorted(set(params) & set(owner)):
            raise ValueError(f"reward term {name!r}: parameter {twice[0]!r} is declared twice (by "
                             f"{owner[twice[0]]!r}); name it in `uses`")
        if unknown := sorted(set(uses) - set(owner)):
            raise ValueError(f"reward term {name!r} uses undeclared parameters {unknown}; declared: {sorted(owner)}")
        REGISTRY[name] = Term(name, func, float(weight), group, params, tuple(uses))
        return func
    return register


def _distance(x: RewardInputs) -> Tensor:
    return (x.state.base_pos[:, :2] - x.target_pos[:, :2]).norm(dim=1)


def _real(x: RewardInputs, mask: Tensor) -> Tensor:
    """A mask as numbers in the state's dtype."""
    return mask.to(x.state.base_pos.dtype)


def _in_window(x: RewardInputs) -> Tensor:
    return _real(x, x.time_left < x.cfg.tracking_window_s)


@term(10.0, params={
    "tracking_window_s": Param(1.0, "the last seconds of an episode that pay the position and heading terms: "
                               "Table 2's 1{t* < 1}"),
    "track_position_slope": Param(0.5, "the 0.5 of Table 2's `track_position`, 1 - 0.5 |r - r*|: steeper, standing "
                                  "0.3 m from the target earns less", gt=0)})
def track_position(x: RewardInputs) -> Tensor:
    return _in_window(x) * (1.0 - x.cfg.track_position_slope * _distance(x))


@term(5.0, uses=("tracking_window_s",))
def track_heading(x: RewardInputs) -> Tensor:
    return _in_window(x) * (1.0 - 0.5 * wrap_angle(x.heading - x.target_heading).abs())


@term(-1e-3, "regularizer")
def joint_velocity(x: RewardInputs) -> Tensor:
    return (x.state.joint_vel ** 2).sum(1)


@term(-1e-5, "regularizer")
def torque(x: RewardInputs) -> Tensor:
    return (x.state.torque ** 2).sum(1)


@term(-1.0, "regularizer")
def joint_velocity_limit(x: RewardInputs) -> Tensor:
    return (x.state.joint_vel.abs() - x.velocity_limit).clamp(min=0.0).sum(1)


@term(-0.2, "regularizer")
def torque_limit(x: RewardInputs) -> Tensor:
    # The applied torque is clipped by the actuator, so the PD demand is what can exceed the limit.
    return (x.state.torque_desired.abs() - x.effort_limit).clamp(min=0.0).sum(1)


@term(-1e-3, "regularizer")
def base_acceleration(x: RewardInputs) -> Tensor:
    dv = (x.state.lin_vel_b - x.prev.lin_vel_b) / x.dt
    dw = (x.state.ang_vel_b - x.prev.ang_vel_b) / x.dt
    return (dv ** 2).sum(1) + 0.02 * (dw ** 2).sum(1)


@term(-2e-3, "regularizer")
def feet_acceleration(x: RewardInputs) -> Tensor:
    return ((x.state.foot_vel - x.prev.foot_vel) / x.dt).norm(dim=-1).sum(1)


@term(-1e-2, "regularizer")
def action_rate(x: RewardInputs) -> Tensor:
    return ((x.targets - x.prev_targets) ** 2).sum(1)


@term(-1e-5, "regularizer", params={
    "feet_force_threshold": Param(700.0, "N: contact force above which `feet_force` charges a foot (squared excess)")})
def feet_force(x: RewardInputs) -> Tensor:
    return ((x.state.foot_force - x.cfg.feet_force_threshold).clamp(min=0.0) ** 2).sum(1)


@term(-1.0, params={
    "dont_wait_speed": Param(0.2, "m/s: below this base speed `dont_wait` counts the robot as standing still"),
    "dont_wait_at_target": Param(True, "Table 2 charges standing still everywhere, at the target too, where "
                                 "`stand_at_target` asks the robot to stand; false exempts S_L = 1 (Rudin et al. "
                                 "2022's stall penalty applies only away from the target). A climb-down expert "
                                 "continued with false stopped 0.9 m short")})
def dont_wait(x: RewardInputs) -> Tensor:
    slow = x.state.lin_vel_b.norm(dim=1) < x.cfg.dont_wait_speed
    if not x.cfg.dont_wait_at_target:
        slow &= ~x.at_target
    return _real(x, slow)


@term(-0.5)
def stand_at_target(x: RewardInputs) -> Tensor:
    return x.at_target * (x.state.joint_pos - x.default_pose).norm(dim=1)


@term(-1.0, "regularizer")
def collision(x: RewardInputs) -> Tensor:
    return _real(x, x.state.collision)


@term(-2e3)
def termination(x: RewardInputs) -> Tensor:
    return _real(x, x.terminated)


@term(0.0, "exploration")
def move_to_target(x: RewardInputs) -> Tensor:
    """Exploration term (Rudin et al. 2022): cosine between base velocity and the direction to the target."""
    to_target = x.target_pos[:, :2] - x.state.base_pos[:, :2]
    v = x.state.lin_vel_w[:, :2]
    cos = (v * to_target).sum(1) / (v.norm(dim=1) * to_target.norm(dim=1) + 1e-6)
    far = _distance(x) > 0.25  # at the target, standing still is right
    return (cos * v.norm(dim=1).clamp(max=1.0)).where(far, 0.0)


@term(0.0, "exploration", params={
    "target_speed": Param(0.8, "m/s of `velocity_to_target`: the course speed that sizes the goal time t*", gt=0),
    "velocity_sigma": Param(0.5, "m/s, the kernel width of `velocity_to_target` (legged_gym's sqrt(0.25))", gt=0),
    "brake_distance": Param(None, "m: within it the reference speed of `velocity_to_target` falls linearly towards "
                            "0; null: full speed up to the success radius, where the experts braked early and stood "
                            "0.3 m short", float | None, gt=0)})
def velocity_to_target(x: RewardInputs) -> Tensor:
    """Exploration term in legged_gym's velocity-tracking form: exp(-|v_xy - v*|^2 / sigma^2), v* pointing at the
    target at the course speed (zero once there). Unlike `move_to_target` it pays something for standing, so a fall
    (which ends the episode) costs the reward that would have followed — the signal that teaches not to fall."""
    to_target = x.target_pos[:, :2] - x.state.base_pos[:, :2]
    dist = to_target.norm(dim=1, keepdim=True)
    speed = x.cfg.target_speed
    if x.cfg.brake_distance is not None:
        speed = speed * (dist / x.cfg.brake_distance).clamp(max=1.0)
    v_ref = (to_target / dist.clamp(min=1e-6) * speed).where(dist > 0.25, 0.0)
    err = ((x.state.lin_vel_w[:, :2] - v_ref) ** 2).sum(1)
    return (-err / x.cfg.velocity_sigma ** 2).exp()


# Views of the entries above, for the config (default weights, known names) and the logs.
TERMS: dict[str, Callable[[RewardInputs], Tensor]] = {n: e.func for n, e in REGISTRY.items()}
# Table 2 of the paper, name -> weight. Not in Table 2, kept at 0 unless a config switches them on: the exploration
# terms `move_to_target` (Rudin et al. 2022, the position-command paper the experts follow) and `velocity_to_target`
# (the same direction in legged_gym's velocity-tracking kernel).
PAPER_REWARDS: dict[str, float] = {n: e.paper_weight for n, e in REGISTRY.items()}
PARAMS: dict[str, Param] = {n: p for e in REGISTRY.values() for n, p in e.params.items()}  # RewardConfig's fields
EXPLORATION = tuple(n for n, e in REGISTRY.items() if e.group == "exploration")
REGULARIZERS = tuple(n for n, e in REGISTRY.items() if e.group == "regularizer")


def compute(x: RewardInputs) -> tuple[Tensor, dict[str, Tensor]]:
    """Total reward and each weighted term (for logging)."""
    scale = x.dt if x.cfg.scale_by_dt else 1.0
    p, start = x.shaping_progress, x.cfg.penalty_start_scale
    total = x.state.base_pos.new_zeros(x.state.base_pos.shape[0])
    terms = {}
    for name, weight in x.cfg.weights.items():
        if weight == 0.0:
            continue
        entry = REGISTRY[name]
        value = weight * scale * entry.func(x)
        if entry.group == "exploration":
            value = value * (1.0 - p)
        elif entry.group == "regularizer":  # grow to their full weight as shaping fades
            value = value * (start + (1.0 - start) * p)
        terms[name] = value
        if name not in x.cfg.unclipped:
            total += value
    if x.cfg.only_positive:
        total = total.clamp(min=0.0)
    for name in x.cfg.unclipped:
        total += terms.get(name, 0.0)
    return total, terms
