"""`make gpu-check`: make the checkout light, check here that each device call fits, and print the two calls.

    python3 gpu/calls.py check [--seconds 540]   # light (+ watchdog), preflight, the two calls as JSON; or refuse
    python3 gpu/calls.py report BACK             # the figures of a call 2's $OUT folder, one line per step

Nothing here spends device time: a part missing or damaged, or a call over 64 MiB, is refused before call 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import light  # noqa: E402
from parts import CALL_LIMIT, MIB, PartError, folder_bytes, verify_all  # noqa: E402

CARRY = {1: ".gpu/a", 2: ".gpu/b"}
START_S = 120  # a fresh machine's start before call 1 (minutes, counted in the device budget)
GAP_S = 30  # a machine stays warm this long after a call: call 2 must come inside it
RETRY_LOSS_S = 140  # a missed window: the cold call 2 restarts a machine (~2 min) before it says part A is missing


def calls(seconds: int) -> list[dict]:
    """The two device-tool calls, exactly as the lead makes them (the run tool's command, carry, timeout_s)."""
    return [{"command": "python3 gpu/device.py 1", "carry": [CARRY[1]], "timeout_s": 120},
            {"command": f"PYTHONUNBUFFERED=1 python3 gpu/device.py 2 --seconds {seconds}", "carry": [CARRY[2]],
             "timeout_s": seconds + 40}]


def preflight(repo: Path) -> list[dict]:
    """Each call's bytes (light tree + its carry), checked against the limit; raises PartError naming the part."""
    if not (repo / ".gpu" / "a" / "manifest.json").is_file():
        raise PartError(f"part a: {repo / '.gpu' / 'a'} holds no pack: run `make gpu-pack` first")
    verify_all(repo / ".gpu")
    tree = light.travel_bytes(repo, light=False)
    out = []
    for n, carry in CARRY.items():
        total = tree + folder_bytes(repo / carry)
        part = carry.rsplit("/", 1)[1]
        if total > CALL_LIMIT:
            hint = "" if light.is_light(repo) else " (the checkout is not light: `make gpu-check` makes it so)"
            raise PartError(f"part {part}: call {n} would carry {total / MIB:.1f} MiB (tree {tree / MIB:.1f} + part "
                            f"{folder_bytes(repo / carry) / MIB:.1f}) > {CALL_LIMIT // MIB} MiB{hint}")
        out.append({"call": n, "part": part, "tree_mib": round(tree / MIB, 2), "total_mib": round(total / MIB, 2)})
    return out


def check(repo: Path, seconds: int, minutes: float) -> int:
    """Light with a watchdog, then the preflight; a refusal restores at once."""
    if not light.is_light(repo):
        print(light.light(repo, minutes), file=sys.stderr)
    try:
        sizes = preflight(repo)
    except PartError as e:
        print(f"gpu-check: {e}", file=sys.stderr)
        print(light.restore(repo), file=sys.stderr)
        return 1
    budget = START_S + 30 + GAP_S + calls(seconds)[1]["timeout_s"]  # call 1: transfer + check, ~30 s
    for s, c in zip(sizes, calls(seconds)):
        print(f"call {s['call']} ({s['total_mib']} MiB): {json.dumps(c)}")
    retry = max(120, seconds - RETRY_LOSS_S)
    print(f"call 2 after a cold restart: {json.dumps(calls(retry)[1])}")
    print(f"Make call 2 as the very next action after call 1 replies: the machine stays warm {GAP_S} s, and part A "
          f"with it. About {budget / 60:.1f} of the 15 device minutes, the machine's start included. If call 2 says "
          "part A is missing, the machine went cold: make call 1 again at once (the machine that answered is warm), "
          "then 'call 2 after a cold restart' above. Then `make gpu-restore` (a watchdog does it on its own "
          "otherwise), and `make gpu-eval BACK=<call 2's files_at>`.")
    return 0


def report(back: Path) -> int:
    """One line per step of a call 2's steps.jsonl: what the docs' GPU figures are read from."""
    path = back / "steps.jsonl"
    if not path.is_file():
        print(f"gpu-eval: {path} is missing: not a call 2's $OUT folder", file=sys.stderr)
        return 1
    keys = ("gpu", "cuda", "warp", "env_steps_per_s", "physics_steps_per_s", "ratio", "iteration_steps_per_s",
            "collect_steps_per_s", "update_s", "peak_rss_mb", "max_base_pos_err_m", "max_joint_pos_err_rad",
            "depth_mean_abs_err_m", "nan_resets", "iterations", "iteration_s", "files", "error")
    for line in map(json.loads, path.read_text().splitlines()):
        res = {**line.get("result", {}), **line}
        shown = {k: res[k] for k in keys if k in res}
        print(f"{line['step']:28s} rc={line.get('rc')} {line.get('seconds', '')}s {json.dumps(shown)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="gpu/calls.py", description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("check", "report"))
    ap.add_argument("back", nargs="?", type=Path, help="with report: call 2's $OUT folder as fetched")
    ap.add_argument("--repo", type=Path, default=Path("."))
    ap.add_argument("--seconds", type=int, default=540, help="call 2's own deadline (its timeout_s is 40 s more)")
    ap.add_argument("--minutes", type=float, default=30, help="the watchdog restores the checkout after these")
    args = ap.parse_args(argv)
    if args.action == "report":
        return report(args.back) if args.back else ap.error("report needs BACK")
    try:
        return check(args.repo.resolve(), args.seconds, args.minutes)
    except light.LightError as e:
        print(f"gpu-check: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
