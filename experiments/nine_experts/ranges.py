"""The committed experts of this experiment against the walk expert on their own terrains, over their trained
ranges: the difficulties at which they succeed. One `parkour evaluate` per terrain and difficulty holds every
policy, so all of them run the same courses. Prints a Markdown table (success %, 95 % Wilson interval).

    python experiments/nine_experts/ranges.py [EPISODES] [POLICY_DIR ...]   (default: 32)

A POLICY_DIR (e.g. an uncommitted control arm, packed with `parkour registry pack`) joins the experts of the
terrain it was trained on.
"""
import json
import subprocess
import sys
from pathlib import Path

TERRAINS = {  # terrain: (its newest committed experts; the difficulties to judge them at)
    "climb_down": (["lt_expert_climb_down3"], (0.0, 0.1, 0.2)),
    "tables": (["lt_expert_tables2"], (0.0, 0.25, 0.45)),
    "rock_pile": (["lt_expert_rock_pile2"], (0.0, 0.1, 0.2)),
    "low_wall": (["lt_expert_low_wall2"], (0.0, 0.1, 0.2)),
    "beams": (["lt_expert_beams2", "lt_expert_beams3"], (0.0, 0.1, 0.2)),
}
WALK = "checkpoints/lt_expert_walk_tuned"


def pct(r: dict) -> str:
    return f"{100 * r['success_rate']:.0f} ({100 * r['ci_low']:.0f}–{100 * r['ci_high']:.0f})"


def trained_terrain(policy_dir: str) -> str:
    terrains = json.loads((Path(policy_dir) / "config.json").read_text())["stage"]["terrains"]
    if len(terrains) != 1 or next(iter(terrains)) not in TERRAINS:
        sys.exit(f"{policy_dir}/config.json: stage.terrains {sorted(terrains)} is not one of {sorted(TERRAINS)}")
    return next(iter(terrains))


def main(episodes: int, extra: list[str]) -> None:
    extra_terrain = {d.rstrip("/"): trained_terrain(d) for d in extra}
    print("| terrain | difficulty | expert | expert, % | walk expert, % |\n|---|---:|---|---:|---:|")
    for terrain, (experts, difficulties) in TERRAINS.items():
        refs = [f"checkpoints/{p}" for p in experts] + [d for d, t in extra_terrain.items() if t == terrain]
        for d in difficulties:
            out = subprocess.run(["parkour", "evaluate", *refs, WALK, "--terrain", terrain, "--difficulty", str(d),
                                  "--episodes", str(episodes), "--num-envs", str(episodes), "--json"],
                                 check=True, capture_output=True, text=True)
            rows = {r["policy"]: r for r in json.loads(out.stdout)}
            for k, ref in enumerate(refs):
                walk = pct(rows[Path(WALK).name]) if k == 0 else "″"
                name = Path(ref).name
                print(f"| `{terrain}` | {d:g} | `{name}` | {pct(rows[name])} | {walk} |", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 32, sys.argv[2:])
