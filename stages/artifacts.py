"""What every policy artifact directory holds, written the same way by every stage.

    policy.pt     rsl_rl checkpoint; infos["policy"] = stages.models_io.policy_infos(...), infos["curves"]
    curves.csv    one row per training iteration (loss, steps/s, success per terrain)
    config.json   the stage config and the rsl_rl runner config it produced
"""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path
from typing import Any

POLICY_FILE = "policy.pt"


def dir_digest(path: Path) -> str:
    """Hash of a directory's files (relative names and bytes): an artifact's identity as an input."""
    h = hashlib.sha256()
    path = Path(path)
    for f in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(f"{f.relative_to(path)}\0".encode())
        with f.open("rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        h.update(b"\0")
    return h.hexdigest()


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
