"""The committed experts of this experiment against the walk expert on their own terrains, over their trained
ranges: the difficulties at which they succeed. One `parkour evaluate` per terrain and difficulty holds every
policy, so all of them run the same courses. Prints a Markdown table (success %, 95 % Wilson interval).

    python experiments/nine_experts/ranges.py [EPISODES]   (default: 32)
"""
import json
import subprocess
import sys

TERRAINS = {  # terrain: (its experts, both rounds of the experiment; the difficulties to judge them at)
    "climb_down": (["lt_expert_climb_down2", "lt_expert_climb_down3"], (0.0, 0.1, 0.2)),
    "tables": (["lt_expert_tables2"], (0.0, 0.25, 0.45)),
    "rock_pile": (["lt_expert_rock_pile", "lt_expert_rock_pile2"], (0.0, 0.1, 0.2)),
    "low_wall": (["lt_expert_low_wall", "lt_expert_low_wall2"], (0.0, 0.1, 0.2)),
    "beams": (["lt_expert_beams2"], (0.0, 0.1, 0.2)),
}
WALK = "lt_expert_walk_tuned"


def pct(r: dict) -> str:
    return f"{100 * r['success_rate']:.0f} ({100 * r['ci_low']:.0f}–{100 * r['ci_high']:.0f})"


def main(episodes: int) -> None:
    print("| terrain | difficulty | expert | expert, % | walk expert, % |\n|---|---:|---|---:|---:|")
    for terrain, (experts, difficulties) in TERRAINS.items():
        for d in difficulties:
            refs = [f"checkpoints/{p}" for p in (*experts, WALK)]
            out = subprocess.run(["parkour", "evaluate", *refs, "--terrain", terrain, "--difficulty", str(d),
                                  "--episodes", str(episodes), "--num-envs", str(episodes), "--json"],
                                 check=True, capture_output=True, text=True)
            rows = {r["policy"]: r for r in json.loads(out.stdout)}
            for k, expert in enumerate(experts):
                walk = pct(rows[WALK]) if k == 0 else "″"
                print(f"| `{terrain}` | {d:g} | `{expert}` | {pct(rows[expert])} | {walk} |", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 32)
