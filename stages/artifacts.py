"""What every policy artifact directory holds, written the same way by every stage (the contract, file names and
identity: registry/contract.py)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from registry.contract import POLICY_FILE, dir_digest  # noqa: F401 — re-exported for the stages


def write_curves(curves: list[dict], path: Path) -> None:
    keys = list(dict.fromkeys(k for row in curves for k in row))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(curves)


def policy_env_spec(infos: dict[str, Any]) -> dict[str, Any]:
    """The env spec the registry records: observation groups, their layout and its hash, and the action size."""
    p = infos["policy"]
    return {"obs_groups": p["obs_groups"], "obs_layout": p["obs_layout"], "layout_hash": p["layout_hash"],
            "num_actions": 12}


def write_policy_artifact(out: Path, runner, infos: dict[str, Any], curves: list[dict], config: dict[str, Any]) -> None:
    """The finished artifact: the final checkpoint (same format as the resumable one), its curves and its config."""
    from stages.training import save_checkpoint

    save_checkpoint(runner, out / POLICY_FILE, curves, infos)
    write_curves(curves, out / "curves.csv")
    (out / "config.json").write_text(json.dumps(config, indent=2, default=str))


def trained_on(d: Path) -> dict[str, tuple[float, float]]:
    """Terrain -> difficulty range a policy artifact trained on (the stage config its config.json records)."""
    try:
        config = json.loads((d / "config.json").read_text())
        stage = config["stage"]
    except (OSError, ValueError, KeyError):
        return {}
    env = stage.get("env", {}) or {}
    default = tuple(env.get("difficulty_range", (0.0, 1.0)))
    ranges = env.get("difficulty_ranges", {}) or {}
    terrains = stage.get("terrains") or config.get("terrains") or {}  # the stage's default mix: what it chose
    return {t: tuple(ranges.get(t, default)) for t in terrains}
