"""The committed experts under the faster leg collision model (`env.leg_capsules: false`: only the sphere feet and
knees of the legs collide) against today's, each on its own terrain at a difficulty it was trained at, on the same
seeded courses. Prints a Markdown table (success %, 95 % Wilson interval).

    python experiments/throughput/leg_capsules.py [EPISODES]   (default: 64)
"""
import json
import subprocess
import sys

CELLS = {  # expert: (its terrain, a difficulty of its documented range)
    "lt_expert_walk_tuned": ("walk", 0.3),
    "lt_expert_climb": ("climb", 0.1),
    "lt_expert_climb_down3": ("climb_down", 0.0),
    "lt_expert_jump6": ("jump", 0.1),
    "lt_expert_tables2": ("tables", 0.25),
    "lt_expert_rock_pile2": ("rock_pile", 0.0),
    "lt_expert_low_wall2": ("low_wall", 0.0),
    "lt_expert_beams3": ("beams", 0.1),
    "lt_expert_stones3": ("stepping_stones", 0.1),
}


def rate(policy: str, terrain: str, difficulty: float, episodes: int, env: list[str]) -> str:
    out = subprocess.run(["parkour", "evaluate", f"checkpoints/{policy}", "--terrain", terrain, "--difficulty",
                          str(difficulty), "--episodes", str(episodes), "--num-envs", str(episodes), "--json", *env],
                         check=True, capture_output=True, text=True)
    r = json.loads(out.stdout)[0]
    return f"{100 * r['success_rate']:.0f} ({100 * r['ci_low']:.0f}–{100 * r['ci_high']:.0f})"


def main(episodes: int) -> None:
    print("| expert | terrain | difficulty | leg capsules collide (today), % | feet and knees only, % |")
    print("|---|---|---:|---:|---:|")
    for policy, (terrain, d) in CELLS.items():
        today = rate(policy, terrain, d, episodes, [])
        fast = rate(policy, terrain, d, episodes, ["--env", "leg_capsules=false"])
        print(f"| `{policy}` | `{terrain}` | {d:g} | {today} | {fast} |", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 64)
