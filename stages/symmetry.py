"""Left-right mirror of the quadruped, written once for observations and actions.

Mirroring is the reflection y -> -y of the base frame. Joints: LF<->RF and LH<->RH swap, and the HAA angle (a rotation
about the forward axis) changes sign while HFE/KFE (about the lateral axis) keep it. This assumes left and right legs
share joint axis directions, as ANYmal's do (the HAA range of the right legs is the left one mirrored). Vectors flip
their y component, pseudo-vectors (angular velocity) their x and z components.

`augment` has the signature rsl_rl 6.1's `Symmetry` extension calls: `f(env=, obs=, actions=)` returning the batch
with the mirrored copy appended (`[original; mirrored]`) or `None` for an input given as `None`.
"""

from __future__ import annotations

from typing import Any, Callable

import torch
from tensordict import TensorDict

from sim import layout as L

# --- signed permutations: mirrored[..., k] = sign[k] * x[..., perm[k]] ---------------------------------------------

SignedPerm = tuple[list[int], list[float]]
_LEG_SWAP = {"LF": "RF", "RF": "LF", "LH": "RH", "RH": "LH"}


def _joint_perm_sign() -> SignedPerm:
    index = {name: i for i, name in enumerate(L.JOINT_NAMES)}
    perm, sign = [], []
    for name in L.JOINT_NAMES:
        leg, joint = name.split("_")
        perm.append(index[f"{_LEG_SWAP[leg]}_{joint}"])
        sign.append(-1.0 if joint == "HAA" else 1.0)
    return perm, sign


def _group_perm_sign(group: L.Group, per_segment: dict[str, SignedPerm]) -> SignedPerm:
    """Assemble a group's signed permutation from per-segment ones (segment-local indices); others stay as they are."""
    perm, sign = list(range(group.size)), [1.0] * group.size
    for seg, (p, s) in per_segment.items():
        sl = group.slice(seg)
        if len(p) != sl.stop - sl.start:
            raise ValueError(f"mirror of {group.name}.{seg}: {len(p)} entries for a segment of {sl.stop - sl.start}")
        for k, (pk, sk) in enumerate(zip(p, s)):
            perm[sl.start + k] = sl.start + pk
            sign[sl.start + k] = sk
    return perm, sign


def _flip_signs(signs: tuple[float, ...]) -> SignedPerm:
    return list(range(len(signs))), list(signs)


def _grid_perm(spec: L.ElevationGridSpec) -> SignedPerm:
    # Row-major (nx, ny) with y running from -length_y/2 to +length_y/2 across columns: y -> -y flips the columns.
    nx, ny = spec.shape
    return [i * ny + (ny - 1 - j) for i in range(nx) for j in range(ny)], [1.0] * (nx * ny)


def _scan_perm(n: int) -> SignedPerm:
    # Ray k points at k * 360/n degrees counter-clockwise from +x; theta -> -theta maps ray k to ray (n - k) mod n.
    return [(n - k) % n for k in range(n)], [1.0] * n


_JOINTS = _joint_perm_sign()
_SIGNED_PERMS: dict[str, SignedPerm] = {
    "proprio": _group_perm_sign(L.PROPRIO, {
        "base_lin_vel": _flip_signs((1.0, -1.0, 1.0)),
        "base_ang_vel": _flip_signs((-1.0, 1.0, -1.0)),
        "projected_gravity": _flip_signs((1.0, -1.0, 1.0)),
        "joint_pos": _JOINTS,
        "joint_vel": _JOINTS,
        "last_action": _JOINTS,
    }),
    "command": _group_perm_sign(L.COMMAND, {
        "target_pos": _flip_signs((1.0, -1.0, 1.0)),
        "heading_error": _flip_signs((-1.0, 1.0)),  # sin flips, cos stays
    }),
    "elevation_fine": _group_perm_sign(L.ELEVATION_FINE_GROUP, {"heights": _grid_perm(L.ELEVATION_FINE)}),
    "elevation_coarse": _group_perm_sign(L.ELEVATION_COARSE_GROUP, {"heights": _grid_perm(L.ELEVATION_COARSE)}),
    "scan": _group_perm_sign(L.SCAN, {"ranges": _scan_perm(L.SCAN_RAYS)}),
}


class _SignedPermutation:
    """Applies a signed permutation on the last axis; tensors are cached per (device, dtype)."""

    def __init__(self, perm: list[int], sign: list[float]):
        self.perm, self.sign = perm, sign
        self._cache: dict[tuple[torch.device, torch.dtype], tuple[torch.Tensor, torch.Tensor]] = {}

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[-1] != len(self.perm):
            raise ValueError(f"expected last dimension {len(self.perm)}, got shape {tuple(x.shape)}")
        key = (x.device, x.dtype)
        if key not in self._cache:
            with torch.inference_mode(False):  # normal tensors: autograd may save them (mirror loss)
                self._cache[key] = (torch.tensor(self.perm, device=x.device),
                                    torch.tensor(self.sign, device=x.device, dtype=x.dtype))
        perm, sign = self._cache[key]
        return x[..., perm] * sign


def _mirror_depth(x: torch.Tensor) -> torch.Tensor:
    # The cameras sit on the body's centre plane (|y| = 2.5 cm, neglected), so each one's mirror image is itself flipped
    # horizontally; the camera order (front upper, front lower, rear upper, rear lower) is unchanged.
    return x.flip(-1)


def _identity(x: torch.Tensor) -> torch.Tensor:
    return x


MIRRORS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    **{name: _SignedPermutation(p, s) for name, (p, s) in _SIGNED_PERMS.items()},
    "depth": _mirror_depth,
    "terrain_id": _identity,
}
_ACTIONS = _SignedPermutation(*_JOINTS)


def register_mirror(group: str, fn: Callable[[torch.Tensor], torch.Tensor]) -> None:
    """Add the mirror of an extra observation group (e.g. a per-camera flag: `lambda x: x` keeps it)."""
    MIRRORS[group] = fn


def mirror_obs(group: str, x: torch.Tensor) -> torch.Tensor:
    """Mirror one observation group; `x` has any leading batch dimensions."""
    if group not in MIRRORS:
        raise KeyError(f"no left-right mirror for observation group {group!r}; known: {sorted(MIRRORS)} "
                       "(add one with stages.symmetry.register_mirror)")
    return MIRRORS[group](x)


def mirror_actions(a: torch.Tensor) -> torch.Tensor:
    """Mirror joint-space actions (12, order of sim.layout.JOINT_NAMES) with any leading batch dimensions."""
    return _ACTIONS(a)


def mirror_tensordict(obs: TensorDict) -> TensorDict:
    return TensorDict({k: mirror_obs(k, v) for k, v in obs.items()}, batch_size=obs.batch_size, device=obs.device)


def augment(env: Any = None, obs: TensorDict | None = None,
            actions: torch.Tensor | None = None) -> tuple[TensorDict | None, torch.Tensor | None]:
    """rsl_rl symmetry hook: return `[x; mirror(x)]` along the batch axis for observations and actions."""
    obs_aug = None if obs is None else torch.cat([obs, mirror_tensordict(obs)], dim=0)
    act_aug = None if actions is None else torch.cat([actions, mirror_actions(actions)], dim=0)
    return obs_aug, act_aug
