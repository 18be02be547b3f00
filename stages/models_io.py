"""Policy checkpoints: the metadata stored with them, the layout check, and loading a student into a PPO actor.

rsl_rl's runners save `{"actor_state_dict" | "student_state_dict", ..., "iter", "infos"}`; we put our metadata under
`infos["policy"]` (`runner.save(path, infos=policy_infos(...))`): the model kind, its class config, the observation
groups it reads and their layout (shapes + segment names) with `sim.layout.layout_hash`, so a checkpoint trained on
another layout is refused with both layouts named.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch
import torch.nn as nn
from tensordict import TensorDict

from registry.contract import STUDENT_KINDS
from sim.layout import GROUPS, layout_hash

if TYPE_CHECKING:
    from stages.base import InputArtifact

POLICY_KINDS = ("expert", "student")


def obs_layout(obs: TensorDict, groups: list[str] | tuple[str, ...]) -> dict[str, list[int]]:
    """{group: per-env shape} of the given groups in an env's observations."""
    missing = [g for g in groups if g not in obs.keys()]
    if missing:
        raise KeyError(f"observation groups {missing} not in the env's observations {list(obs.keys())}")
    return {g: list(obs[g].shape[1:]) for g in groups}


def describe_layout(layout: dict[str, list[int]]) -> dict[str, dict[str, Any]]:
    """Shapes plus segment names: what `layout_hash` fingerprints, in readable form for error messages."""
    return {g: {"shape": list(s), "segments": [seg.name for seg in GROUPS[g].segments] if g in GROUPS else []}
            for g, s in sorted(layout.items())}


def policy_infos(kind: str, model_cfg: dict, obs_groups: list[str] | tuple[str, ...], obs: TensorDict,
                 terrains: list[str] | tuple[str, ...] = (), name: str = "",
                 actuation: dict[str, Any] | None = None) -> dict[str, Any]:
    """`infos` for `runner.save(path, infos=...)`: what a later stage needs to rebuild and check the policy."""
    if kind not in POLICY_KINDS:
        raise ValueError(f"policy kind must be one of {POLICY_KINDS}, got {kind!r}")
    layout = obs_layout(obs, obs_groups)
    return {"policy": {
        "kind": kind,
        "name": name,
        "model_cfg": dict(model_cfg),
        "obs_groups": list(obs_groups),
        "obs_layout": describe_layout(layout),
        "layout_hash": layout_hash(layout),
        "terrains": list(terrains),
        "actuation": dict(actuation or {}),  # robot variant, PD gains and action scale of the env it trained in
    }}


def read_policy_infos(checkpoint: dict, source: str | Path, kind: str) -> dict[str, Any]:
    info = (checkpoint.get("infos") or {}).get("policy")
    if info is None:
        raise ValueError(f"{source}: checkpoint has no infos['policy'] metadata (save it with "
                         "runner.save(path, infos=stages.models_io.policy_infos(...)))")
    if info.get("kind") != kind:
        raise ValueError(f"{source}: checkpoint holds a policy of kind {info.get('kind')!r}, expected {kind!r}")
    return info


def check_layout(info: dict[str, Any], obs: TensorDict, what: str, actuation: dict[str, Any] | None = None
                 ) -> None:
    """Refuse a policy whose observation layout, or (given `actuation`) whose robot variant, PD gains or action
    scale differ from the env's, naming both. A policy saved before policies recorded their variant is checked on its
    gains and scale alone."""
    theirs_act, ours = dict(info.get("actuation") or {}), dict(actuation or {})
    theirs_robot, our_robot = theirs_act.pop("robot", None), ours.pop("robot", None)
    if theirs_robot and our_robot and theirs_robot != our_robot:
        raise ValueError(f"{what}: trained on robot {theirs_robot}, but this stage's env is robot {our_robot}; name "
                         f"robot: {theirs_robot} in the pipeline (or env.robot in this stage)")
    if ours and theirs_act and any(theirs_act.get(k) != v for k, v in ours.items()):
        raise ValueError(f"{what}: trained with actuation {theirs_act}, but the env has {ours}; set the "
                         "same env.pd_stiffness / env.pd_damping in this stage")
    env = obs_layout(obs, info["obs_groups"])
    if layout_hash(env) != info["layout_hash"]:
        theirs, ours = info["obs_layout"], describe_layout(env)
        differ = [g for g in ours if theirs.get(g) != ours[g]] or "segment names"
        raise ValueError(f"{what}: observation layout differs from the env's in {differ}: trained on {theirs} "
                         f"(hash {info['layout_hash']}), but the env provides {ours} (hash {layout_hash(env)})")


def widen_inputs(state: dict[str, torch.Tensor], old_groups: list[str], new_groups: list[str] | tuple[str, ...],
                 obs: TensorDict, what: str) -> dict[str, torch.Tensor]:
    """An MLP actor's weights for `new_groups` = `old_groups` + more: rsl_rl concatenates the groups in order, so the
    added inputs are trailing columns of the first layer, set to zero (and normalised as mean 0, variance 1 until
    the running statistics learn them): the widened policy acts exactly as the old one."""
    new_groups = list(new_groups)
    if new_groups[:len(old_groups)] != list(old_groups) or "mlp.0.weight" not in state:
        raise ValueError(f"{what}: an MLP actor on {list(old_groups)} can only start one that reads those groups "
                         f"first and more after them; actor_obs is {new_groups}")
    extra = sum(obs[g].shape[-1] for g in new_groups[len(old_groups):])
    out = dict(state)
    w = state["mlp.0.weight"]
    out["mlp.0.weight"] = torch.cat([w, w.new_zeros(w.shape[0], extra)], dim=1)
    for key, fill in (("obs_normalizer._mean", 0.0), ("obs_normalizer._var", 1.0), ("obs_normalizer._std", 1.0)):
        if key in state:
            v = state[key]
            out[key] = torch.cat([v, v.new_full((*v.shape[:-1], extra), fill)], dim=-1)
    return out


def load_student_weights(actor: nn.Module, checkpoint: dict, source: str | Path = "checkpoint",
                         drop_distribution: bool = True) -> None:
    """Load a foundation (`student_state_dict`) or fine-tuned (`actor_state_dict`) student into `actor` exactly.

    With `drop_distribution` the checkpoint's action std is dropped, so the actor keeps the (small) initial std it was
    built with. Anything else that does not match the actor's parameters and buffers one-to-one is refused.
    """
    state = checkpoint.get("student_state_dict") or checkpoint.get("actor_state_dict")
    if state is None:
        raise ValueError(f"{source}: no student_state_dict or actor_state_dict; not a student checkpoint")
    own = actor.state_dict()
    if drop_distribution:
        state = {k: v for k, v in state.items() if not k.startswith("distribution.")}
        own = {k: v for k, v in own.items() if not k.startswith("distribution.")}
    missing, unexpected = sorted(set(own) - set(state)), sorted(set(state) - set(own))
    wrong = sorted(k for k in set(own) & set(state) if own[k].shape != state[k].shape)
    if missing or unexpected or wrong:
        raise ValueError(f"{source}: not a student of this architecture (missing {missing[:4]}, unexpected "
                         f"{unexpected[:4]}, shape mismatch {wrong[:4]})")
    actor.load_state_dict(state, strict=not drop_distribution)


def load_checkpoint(path: str | Path) -> dict:
    # rsl_rl checkpoints hold plain Python objects (infos); they are our own files, not untrusted input.
    return torch.load(path, map_location="cpu", weights_only=False)


def student_start(inputs: dict[str, Any], stage: str, required: bool = True) -> InputArtifact | None:
    """The `start` input of a stage that continues a student (fine-tuning, continued distillation), checked."""
    start = inputs.get("start")
    if isinstance(start, list):
        if len(start) > 1 or (required and not start):
            raise ValueError(f"{stage}: input 'start' takes one artifact, got {len(start)}")
        start = start[0] if start else None
    if start is None:
        if required:
            raise ValueError(f"{stage}: input 'start' is missing (a foundation or finetuned artifact)")
        return None
    if start.kind and start.kind not in STUDENT_KINDS:
        raise ValueError(f"{stage}: inputs.start {start.ref} is an artifact of kind {start.kind!r}, not a student; "
                         f"{stage} starts from one of {STUDENT_KINDS}")
    return start


def read_student_start(start: InputArtifact, stage: str, policy_file: str) -> tuple[dict, dict, Path]:
    """The start checkpoint and its policy metadata; refuses anything that is not a student."""
    path = Path(start.path) / policy_file
    ckpt = load_checkpoint(path)
    try:
        info = read_policy_infos(ckpt, path, "student")
    except ValueError as e:
        raise ValueError(f"{stage}: inputs.start {start.ref} is not a student: {e}") from None
    return ckpt, info, path
