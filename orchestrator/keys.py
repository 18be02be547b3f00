"""Content keys: what decides whether a stage's artifact can be reused.

key = hash(kind, resolved config, input artifact digests, env-spec hash, mujoco/torch/rsl-rl-lib versions, the code
version of the kind's sources (orchestrator.codehash), terrain fingerprints). Inputs enter by the digest of their
*files*, so a forced rerun that changes an expert's weights reruns its descendants, while a bit-identical rerun does
not. Nothing here imports torch or mujoco:
versions come from package metadata, so a fully cached pipeline decides in milliseconds.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from orchestrator.codehash import closure_hash
from sim.config import EnvConfig
from stages.base import StageConfig

LIBRARIES = ("mujoco", "torch", "rsl-rl-lib")
CODE_PACKAGES = ("sim", "terrains", "stages")  # what a stage's result depends on (not the orchestrator)
_CODE_SUFFIXES = (".py", ".yaml", ".yml", ".xml", ".json")


def sha(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


@lru_cache(maxsize=None)
def library_versions() -> dict[str, str]:
    out = {}
    for lib in LIBRARIES:
        try:
            out[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            out[lib] = "absent"
    return out


def code_version(kind: str | None = None) -> str:
    """Hash of the project source a stage kind's result depends on (orchestrator.codehash: the modules its stage
    and config reach in sim/, terrains/ and stages/), or of all of it for an unknown kind; `$PARKOUR_CODE_VERSION`
    (e.g. a git tag) overrides it, to keep caches across edits you know change no result."""
    return os.environ.get("PARKOUR_CODE_VERSION") or _source_hash(kind)


@lru_cache(maxsize=None)
def _source_hash(kind: str | None) -> str:
    from stages.base import STAGE_KINDS

    if kind in STAGE_KINDS:
        return closure_hash(tuple(t.partition(":")[0] for t in STAGE_KINDS[kind]), CODE_PACKAGES)
    h = hashlib.sha256()
    for pkg in CODE_PACKAGES:
        spec = importlib.util.find_spec(pkg)
        for root in (spec.submodule_search_locations or []) if spec else []:
            root = Path(root)
            for f in sorted(p for p in root.rglob("*") if p.suffix in _CODE_SUFFIXES and "__pycache__" not in p.parts):
                h.update(f"{pkg}/{f.relative_to(root)}\0".encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def terrain_names(config: StageConfig) -> list[str]:
    t = getattr(config, "terrains", None)
    if t is None:
        return []
    if isinstance(t, str):
        return [t]
    if isinstance(t, dict):
        return sorted(t)
    return sorted(str(x) for x in t)


@lru_cache(maxsize=None)
def _fingerprint_fn():
    try:
        from terrains.catalogue import terrain_fingerprint
    except ImportError:  # the catalogue is optional for plugin kinds and tests; a missing terrain fails elsewhere
        return None
    return terrain_fingerprint


@lru_cache(maxsize=1024)
def terrain_fingerprint(name: str) -> str:
    fn = _fingerprint_fn()
    return fn(name) if fn else ""


def terrain_fingerprints(config: StageConfig) -> dict[str, str]:
    return {n: terrain_fingerprint(n) for n in terrain_names(config)}


# the physics a stage runs on when its env names none: EnvConfig's defaults (mujoco.batch on CPU threads)
SIM_DEFAULTS = {k: EnvConfig.model_fields[k].default for k in ("backend", "device")}


def resolved_sim(env: dict[str, Any]) -> dict[str, Any]:
    """A stage's `env` overrides with the physics it runs on as it will resolve on this machine: `device: auto` keyed
    by what it becomes (warp/cuda on a GPU, else the configured backend on the CPU), since their floats differ;
    values equal to the defaults dropped, so a CPU artifact keeps its key however its config spells it."""
    if env.get("device") == "auto":
        from sim.backend import resolve_backend  # mujoco (and warp): only for a config that asks for auto

        backend, device = resolve_backend(env.get("backend", SIM_DEFAULTS["backend"]), "auto", say=lambda _: None)
        env = {**env, "backend": backend, "device": device}
    return {k: v for k, v in env.items() if not (k in SIM_DEFAULTS and v == SIM_DEFAULTS[k])}


def content_key(kind: str, config: StageConfig, input_digests: dict[str, str | list[str]]) -> str:
    dumped = config.model_dump(mode="json", exclude_defaults=True)
    if isinstance(dumped.get("env"), dict) and (env := resolved_sim(dumped["env"])) != dumped["env"]:
        dumped = {**dumped, "env": env} if env else {k: v for k, v in dumped.items() if k != "env"}
    payload = {
        "kind": kind,
        # defaults are code (hashed below): a new optional field leaves existing keys as they were
        "config": dumped,
        "inputs": input_digests,
        "env_spec": sha(config.env_spec()),
        "libraries": library_versions(),
        "code": code_version(kind),
        "terrains": terrain_fingerprints(config),
    }
    return sha(payload)[:24]
