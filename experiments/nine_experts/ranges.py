"""The nine committed experts against the walk expert on their own terrains, at the ends of the ranges where they
succeed. One `parkour evaluate` per terrain and difficulty holds every policy, so all of them run the same courses.
Prints a Markdown table (success %, 95 % Wilson interval).

    python experiments/nine_experts/ranges.py [--episodes N] [--terrain T ...] [POLICY_DIR ...]   (default: 32, all)

A POLICY_DIR (e.g. an uncommitted control arm, packed with `parkour registry pack`) joins the experts of the
terrain it was trained on.
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

TERRAINS = {  # terrain: (its committed experts, the matrix's first; the difficulties to judge them at)
    "walk": (["lt_expert_walk_tuned", "lt_expert_walk_window_fixed"], (0.0, 0.15, 0.3)),
    "climb": (["lt_expert_climb"], (0.0, 0.1)),
    "climb_down": (["lt_expert_climb_down11"], (0.0, 0.1)),
    "jump": (["lt_expert_jump6"], (0.0, 0.1)),
    "tables": (["lt_expert_tables2"], (0.0, 0.25)),
    "rock_pile": (["lt_expert_rock_pile9", "lt_expert_rock_pile5"], (0.0, 0.1)),
    "low_wall": (["lt_expert_low_wall16", "lt_expert_low_wall13"], (0.0, 0.05, 0.1)),
    "beams": (["lt_expert_beams3"], (0.1, 0.2)),
    "stepping_stones": (["lt_expert_stones7", "lt_expert_stones5"], (0.0, 0.1)),
}
WALK = "checkpoints/lt_expert_walk_tuned"


def pct(r: dict) -> str:
    return f"{100 * r['success_rate']:.0f} ({100 * r['ci_low']:.0f}–{100 * r['ci_high']:.0f})"


def trained_terrain(policy_dir: str) -> str:
    terrains = json.loads((Path(policy_dir) / "config.json").read_text())["stage"]["terrains"]
    if len(terrains) != 1 or next(iter(terrains)) not in TERRAINS:
        sys.exit(f"{policy_dir}/config.json: stage.terrains {sorted(terrains)} is not one of {sorted(TERRAINS)}")
    return next(iter(terrains))


def main(episodes: int, terrains: list[str], extra: list[str]) -> None:
    extra_terrain = {d.rstrip("/"): trained_terrain(d) for d in extra}
    print("| terrain | difficulty | expert | expert, % | walk expert, % |\n|---|---:|---|---:|---:|")
    for terrain in terrains:
        experts, difficulties = TERRAINS[terrain]
        committed = [f"checkpoints/{p}" for p in experts]
        for gone in (d for d in committed if not Path(d).is_dir()):  # retired: experiments/README.md restores it
            print(f"ranges.py: {gone} is not in the tree (retired; see experiments/README.md)", file=sys.stderr)
        refs = [d for d in committed if Path(d).is_dir()] + [d for d, t in extra_terrain.items() if t == terrain]
        for d in difficulties:
            judged = refs if WALK in refs else [*refs, WALK]
            out = subprocess.run(["parkour", "evaluate", *judged, "--terrain", terrain, "--difficulty", str(d),
                                  "--episodes", str(episodes), "--num-envs", str(episodes), "--json"],
                                 check=True, capture_output=True, text=True)
            rows = {r["policy"]: r for r in json.loads(out.stdout)}
            # on walk the walk expert is a row of its own; elsewhere its cell is given once per row group
            walk = ["—"] * len(refs) if WALK in refs else [pct(rows[Path(WALK).name])] + ["″"] * (len(refs) - 1)
            for ref, walk_cell in zip(refs, walk):
                name = Path(ref).name
                print(f"| `{terrain}` | {d:g} | `{name}` | {pct(rows[name])} | {walk_cell} |", flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--terrain", action="append", choices=sorted(TERRAINS), help="default: all nine")
    parser.add_argument("policy_dirs", nargs="*")
    args = parser.parse_args()
    main(args.episodes, args.terrain or list(TERRAINS), args.policy_dirs)
