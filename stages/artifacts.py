"""What every policy artifact directory holds, written the same way by every stage.

    policy.pt     rsl_rl checkpoint; infos["policy"] = stages.models_io.policy_infos(...), infos["curves"]
    curves.csv    one row per training iteration (loss, steps/s, success per terrain)
    config.json   the stage config and the rsl_rl runner config it produced
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any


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
