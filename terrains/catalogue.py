"""The terrain catalogue: built-in generators by name (paper's expert, fine-tune and unseen sets) plus user terrains.

User terrains live in `$PARKOUR_HOME/terrains/` (default `./.parkour/terrains/`) as `<name>.yaml`:
`{generator: <builtin name>, params: {<overrides of that generator's config>}}`; a registered mesh is copied next to
it and referenced by a relative `params.path` of the `scan` generator. No MuJoCo, env or training imports here.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from terrains import combos, obstacles, parkour_line, rocks, scan, sparse, walk
from terrains.base import TerrainConfig
from terrains.home import parkour_home
from terrains.tile import Tile

TerrainSet = Literal["expert", "finetune", "unseen", "user"]
_SHARED = ("terrains.base", "terrains.shapes", "terrains.mesh", "terrains.tile")  # code every generator runs


@dataclass(frozen=True)
class Builtin:
    func: Callable[..., Tile]
    config: type[TerrainConfig]
    set: TerrainSet
    modules: tuple[str, ...] = ()  # extra modules whose code shapes the terrain


BUILTINS: dict[str, Builtin] = {
    "walk": Builtin(walk.generate, walk.WalkConfig, "expert"),
    "climb": Builtin(obstacles.climb, obstacles.ClimbConfig, "expert"),
    "climb_down": Builtin(obstacles.climb_down, obstacles.ClimbConfig, "expert"),
    "jump": Builtin(obstacles.jump, obstacles.JumpConfig, "expert"),
    "tables": Builtin(obstacles.tables, obstacles.TablesConfig, "expert"),
    "rock_pile": Builtin(rocks.rock_pile, rocks.RockPileConfig, "expert"),
    "low_wall": Builtin(obstacles.low_wall, obstacles.LowWallConfig, "expert"),
    "beams": Builtin(sparse.beams, sparse.BeamsConfig, "expert"),
    "stepping_stones": Builtin(sparse.stepping_stones, sparse.SteppingStonesConfig, "expert"),
    "parkour_line": Builtin(parkour_line.parkour_line, parkour_line.ParkourLineConfig, "finetune",
                            ("terrains.obstacles",)),
    "scan": Builtin(scan.scan, scan.ScanConfig, "finetune", ("terrains.rubble", "terrains.scanset")),
    "rubble": Builtin(scan.rubble, scan.RubbleTerrainConfig, "finetune", ("terrains.rubble",)),
    "scan_test": Builtin(scan.scan_test, scan.ScanTestConfig, "unseen", ("terrains.rubble", "terrains.scanset")),
    "arranged_rocks": Builtin(rocks.arranged_rocks, rocks.ArrangedRocksConfig, "unseen"),
    "gap_climb": Builtin(combos.gap_climb, combos.GapClimbConfig, "unseen"),
    "climb_down_stones": Builtin(combos.climb_down_stones, combos.ClimbDownStonesConfig, "unseen"),
}
_NAME = re.compile(r"^[a-z][a-z0-9_]{0,63}$")


class TerrainInfo(BaseModel):
    model_config = ConfigDict(frozen=True)

    name: str
    set: TerrainSet
    source: str  # "builtin", or the user terrain's file (its mesh, else its spec)
    generator: str  # the built-in generator that builds it (= name for built-ins)


class UnknownTerrainError(ValueError):
    """Unknown terrain name; the message lists the available names."""


class TerrainSpecError(ValueError):
    """A user terrain spec that cannot be used; one line naming the file and field."""


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    generator: str
    params: dict[str, Any] = {}


def terrains_home() -> Path:
    return parkour_home() / "terrains"


def _user_specs() -> dict[str, Path]:
    home = terrains_home()
    return {p.stem: p for p in sorted(home.glob("*.yaml"))} if home.is_dir() else {}


def _one_line(err: ValidationError, prefix: str = "") -> str:
    """Up to three pydantic errors as `field: message; ...` on one line."""
    parts = [f"{prefix}{'.'.join(str(x) for x in e['loc']) or '(root)'}: {e['msg']}" for e in err.errors()[:3]]
    more = f" (+{err.error_count() - 3} more)" if err.error_count() > 3 else ""
    return "; ".join(parts) + more


def _load_spec(path: Path) -> tuple[_Spec, TerrainConfig]:
    """Parse and validate a spec file; `params.path` (a mesh) is resolved against the spec's folder."""
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise TerrainSpecError(f"{path}: cannot read spec ({' '.join(str(exc).split())})") from None
    try:
        spec = _Spec.model_validate(raw if raw is not None else {})
    except ValidationError as err:
        raise TerrainSpecError(f"{path}: {_one_line(err)}") from None
    if spec.generator not in BUILTINS:
        raise TerrainSpecError(f"{path}: generator: unknown generator {spec.generator!r}; "
                               f"available: {', '.join(BUILTINS)}")
    params = dict(spec.params)
    if isinstance(params.get("path"), str):
        if Path(params["path"]).is_absolute():
            raise TerrainSpecError(f"{path}: params.path: must be relative to the spec's folder")
        params["path"] = str(path.parent / params["path"])
    try:
        cfg = BUILTINS[spec.generator].config.model_validate(params)
    except ValidationError as err:
        raise TerrainSpecError(f"{path}: {_one_line(err, 'params.')}") from None
    return spec, cfg


def _unknown(name: str) -> UnknownTerrainError:
    return UnknownTerrainError(f"unknown terrain {name!r}; available: {', '.join(n.name for n in list_terrains())}")


def list_terrains() -> list[TerrainInfo]:
    infos = [TerrainInfo(name=n, set=b.set, source="builtin", generator=n) for n, b in BUILTINS.items()]
    for name, path in _user_specs().items():
        source, generator = str(path), "?"
        try:
            raw = yaml.safe_load(path.read_text()) or {}
            generator = str(raw.get("generator", "?"))
            mesh = (raw.get("params") or {}).get("path")
            if isinstance(mesh, str):
                source = str(path.parent / mesh)
        except (OSError, yaml.YAMLError, AttributeError):
            pass  # a broken spec still lists; generate() reports what is wrong with it
        infos.append(TerrainInfo(name=name, set="user", source=source, generator=generator))
    return infos


def terrain_config(name: str) -> TerrainConfig:
    """The resolved config a terrain is generated with (defaults for built-ins, spec overrides for user terrains)."""
    if name in BUILTINS:
        return BUILTINS[name].config()
    path = _user_specs().get(name)
    if path is None:
        raise _unknown(name)
    return _load_spec(path)[1]


def generate(name: str, difficulty: float, rng: np.random.Generator) -> Tile:
    if name in BUILTINS:
        return BUILTINS[name].func(difficulty, rng)
    path = _user_specs().get(name)
    if path is None:
        raise _unknown(name)
    spec, cfg = _load_spec(path)
    tile = BUILTINS[spec.generator].func(difficulty, rng, cfg)
    tile.name = name
    return tile


def _code_digest(builtin: Builtin) -> str:
    h = hashlib.sha256()
    for mod in sorted({builtin.func.__module__, *_SHARED, *builtin.modules}):
        h.update(mod.encode())
        h.update(Path(sys.modules[mod].__file__).read_bytes())
    h.update(builtin.func.__qualname__.encode())
    return h.hexdigest()


def terrain_fingerprint(name: str) -> str:
    """Changes whenever what `generate(name, ...)` builds can change: generator code + config, spec, mesh bytes."""
    h = hashlib.sha256()
    if name in BUILTINS:
        b = BUILTINS[name]
        h.update(_code_digest(b).encode())
        h.update(b.config().model_dump_json().encode())
        return h.hexdigest()
    path = _user_specs().get(name)
    if path is None:
        raise _unknown(name)
    spec, cfg = _load_spec(path)
    h.update(_code_digest(BUILTINS[spec.generator]).encode())
    dumped = cfg.model_dump(mode="json")
    mesh = dumped.pop("path", None)
    h.update(json.dumps(dumped, sort_keys=True).encode())
    if mesh is not None:
        try:
            h.update(Path(mesh).read_bytes())
        except OSError as exc:
            raise TerrainSpecError(f"{path}: params.path: cannot read {mesh} ({exc.strerror})") from None
    return h.hexdigest()


def register_user_terrain(name: str, *, mesh: Path | None = None, spec: Path | None = None, scale: float = 1.0,
                          up: str = "z", force: bool = False) -> TerrainInfo:
    """Add (or replace) a user terrain from a mesh file (scale/up as in `load_scan`) or a spec YAML; validated
    before anything is written (a mesh by `scan.check_mesh`: its up axis, `force` keeping an `up` it disagrees
    with, and its ground). Mesh files are copied into the store so the catalogue does not depend on them."""
    if (mesh is None) == (spec is None):
        raise ValueError("register_user_terrain: give exactly one of mesh= or spec=")
    if not _NAME.match(name):
        raise TerrainSpecError(f"terrain name {name!r}: use lowercase letters, digits and '_' (start with a letter)")
    if name in BUILTINS:
        raise TerrainSpecError(f"terrain name {name!r} is a built-in terrain; choose another name")
    home = terrains_home()
    if mesh is not None:
        mesh = Path(mesh)
        scan.check_mesh(mesh, scale, up, force)  # ScanError naming the file if it is not a usable mesh
        doc = {"generator": "scan", "params": {"path": f"{name}{mesh.suffix.lower()}", "scale": scale, "up": up}}
        source = mesh
    else:
        spec = Path(spec)
        parsed, cfg = _load_spec(spec)
        doc = {"generator": parsed.generator, "params": dict(parsed.params)}
        source = Path(cfg.path) if getattr(cfg, "path", None) else None
        if source is not None:
            scan.check_mesh(source, cfg.scale, cfg.up, force)
            doc["params"]["path"] = f"{name}{source.suffix.lower()}"
    home.mkdir(parents=True, exist_ok=True)
    if source is not None and source.resolve() != (home / doc["params"]["path"]).resolve():
        shutil.copyfile(source, home / doc["params"]["path"])
    target = home / f"{name}.yaml"
    target.write_text(yaml.safe_dump(doc, sort_keys=False))
    return next(i for i in list_terrains() if i.name == name)
