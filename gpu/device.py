"""The GPU machine's side of `make gpu-check`. Standard library only: it installs the rest.

    python3 gpu/device.py 1                 # call 1: part A arrived whole (it stays while the machine is warm)
    python3 gpu/device.py 2 --seconds 540   # call 2: join A + B, install, measure, train, return the policy

Call 2 runs, in order and each with its own time limit, from source (`python3 -m orchestrator.cli`): the import check,
`sim compare-backends`, `bench env` at three sizes with expert and student observations, `bench train`, then a walk
expert trained for as many iterations as the measured rate fits into the time left. One JSON line per step goes to
$OUT/steps.jsonl (written as it goes: a call cut short still returns what ran), the steps' output to $OUT/log.txt,
and the expert's policy.pt, curves.csv and config.json to $OUT/walk/ for `make gpu-eval` on this side.

PARKOUR_GPU_PROFILE=emulate runs the same steps at toy sizes on mujoco.batch and the CPU (tests/test_gpu_emulation.py).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from parts import PartError, install, load_manifest, verify_part  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
PROFILES = {
    "gpu": {"backend": "warp", "device": "cuda", "sizes": (1024, 4096, 8192), "steps": 100, "rows": 5,
            "compare": ("--device", "cuda", "--num-envs", "4", "--steps", "50"), "train_envs": 4096,
            "bench_iterations": 3, "threads": 8, "max_iterations": 5000, "fallback_iterations": 50,
            # seconds; the first Warp step of each new world compiles kernels (cached in ~/.cache/warp after)
            "limits": {"imports": 60, "compare": 240, "env_first": 180, "env": 90, "train_bench": 180},
            "reserve_s": 20},
    "emulate": {"backend": "batch", "device": "cpu", "sizes": (8, 16, 32), "steps": 5, "rows": 1,
                "compare": ("--device", "cpu", "--num-envs", "2", "--steps", "4"), "train_envs": 16,
                "bench_iterations": 1, "threads": 2, "max_iterations": 3, "fallback_iterations": 2,
                # generous: this runs on a shared 2-core machine (an import alone took 60 s under load)
                "limits": {"imports": 240, "compare": 120, "env_first": 120, "env": 120, "train_bench": 240},
                "reserve_s": 10},
}
MODULES = {"warp-lang": "warp", "mujoco-warp": "mujoco_warp", "mujoco": "mujoco", "pydantic": "pydantic",
           "tensordict": "tensordict", "rsl-rl-lib": "rsl_rl", "trimesh": "trimesh", "gitpython": "git",
           "embreex": "embreex", "mlflow-skinny": "mlflow", "sqlalchemy": "sqlalchemy", "alembic": "alembic"}
LOG_TAIL = 256 << 10  # bytes of each step's output kept in log.txt
MIN_STEP_S = 5  # a step with less time left than this is skipped, not started


class Run:
    """The steps' shared state: deadline, output folder, environment of the child processes."""

    def __init__(self, out: Path, seconds: float, profile: dict, site: Path, home: Path):
        self.t0, self.deadline, self.out, self.profile = time.monotonic(), time.monotonic() + seconds, out, profile
        self.out.mkdir(parents=True, exist_ok=True)
        path = [str(site), str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]
        self.env = {**os.environ, "PYTHONUNBUFFERED": "1", "PARKOUR_HOME": str(home),
                    "PYTHONPATH": os.pathsep.join(path)}
        self.python = [sys.executable, *(["-S"] if sys.flags.no_site else [])]

    def left(self) -> float:
        return self.deadline - time.monotonic()

    def record(self, line: dict) -> dict:
        line = {**line, "at_s": round(time.monotonic() - self.t0, 1)}
        with open(self.out / "steps.jsonl", "a") as f:
            f.write(json.dumps(line) + "\n")
        brief = {k: v for k, v in line.items() if k in ("step", "rc", "seconds", "error")}
        print(json.dumps(brief), flush=True)
        return line

    def step(self, name: str, args: list[str], limit: float, cli: bool = True) -> dict:
        """Run one step under min(limit, time left); its last JSON line of stdout is its result."""
        limit = min(limit, self.left() - self.profile["reserve_s"])
        if limit < MIN_STEP_S:
            return self.record({"step": name, "rc": None, "error": "skipped: no time left"})
        argv = [*self.python, "-m", "orchestrator.cli", *args] if cli else [*self.python, *args]
        t = time.monotonic()
        logs = (self.out / f".{name}.out", self.out / f".{name}.err")
        with open(logs[0], "wb") as out, open(logs[1], "wb") as err:
            proc = subprocess.Popen(argv, cwd=REPO, env=self.env, stdout=out, stderr=err, start_new_session=True)
            rc = _wait(proc, limit)
        stdout, stderr = (p.read_bytes().decode(errors="replace") for p in logs)
        for p in logs:
            p.unlink()
        with open(self.out / "log.txt", "ab") as f:
            f.write(f"\n===== {name}: {' '.join(args)[:300]} (rc {rc})\n".encode()
                    + (stdout + stderr).encode()[-LOG_TAIL:])
        line = {"step": name, "rc": rc, "seconds": round(time.monotonic() - t, 1), "limit_s": round(limit)}
        if (result := last_json(stdout)) is not None:
            line["result"] = result
        if rc != 0:
            last = next((ln for ln in reversed((stdout + stderr).splitlines()) if ln.strip()), "")
            line["error"] = "timed out" if rc == -9 else last[-300:]
        return self.record(line)


def _wait(proc: subprocess.Popen, limit: float) -> int:
    """The child's exit code; past `limit`, SIGTERM to its group (a stage keeps its checkpoint), then SIGKILL: -9."""
    try:
        return proc.wait(timeout=limit)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        return -9


def last_json(text: str) -> dict | None:
    """The last JSON object a step printed: one line (`--json` of the benches) or indented (`stage run --json`)."""
    lines = text.splitlines()
    for i in reversed(range(len(lines))):
        if lines[i].startswith("{"):
            for chunk in (lines[i], "\n".join(lines[i:])):
                try:
                    obj = json.loads(chunk)
                except ValueError:
                    continue
                if isinstance(obj, dict):
                    return obj
    return None


def imports_step(run: Run, packages: dict) -> dict:
    """Each carried package imports (under this Python, beside the image's own), with the GPU torch sees."""
    mods = [m for p, m in MODULES.items() if p in packages]
    code = ("import json, importlib, torch; out = {'torch': torch.__version__, 'cuda': torch.cuda.is_available()}\n"
            "if out['cuda']: out['gpu'] = torch.cuda.get_device_name(0)\n"
            f"for m in {mods!r}:\n"
            "    try: out[m] = getattr(importlib.import_module(m), '__version__', 'ok')\n"
            "    except Exception as e: out[m] = 'error: ' + str(e).splitlines()[0][:200]; out['failed'] = True\n"
            "print(json.dumps(out)); raise SystemExit(1 if out.get('failed') else 0)\n")
    return run.step("imports", ["-c", code], run.profile["limits"]["imports"], cli=False)


def bench_steps(run: Run) -> dict | None:
    """compare-backends, bench env at each size and observation set, bench train; bench train's result."""
    p, lim = run.profile, run.profile["limits"]
    sim = ["--backend", p["backend"], "--device", p["device"]]
    run.step("compare_backends", ["sim", "compare-backends", *p["compare"], "--json"], lim["compare"])
    first = True
    for n in p["sizes"]:
        for obs in ("expert", "student"):
            run.step(f"bench_env_{obs}_{n}", ["bench", "env", "--num-envs", str(n), "--obs", obs, "--steps",
                                              str(p["steps"]), "--num-rows", str(p["rows"]), *sim, "--json"],
                     lim["env_first"] if first else lim["env"])
            first = False
    line = run.step("bench_train", ["bench", "train", "--num-envs", str(p["train_envs"]), "--iterations",
                                    str(p["bench_iterations"]), "--threads", str(p["threads"]), *sim, "--json"],
                    lim["train_bench"])
    return line.get("result") if line["rc"] == 0 else None


def sized_iterations(bench: dict | None, left_s: float, profile: dict) -> tuple[int, dict]:
    """PPO iterations the time left holds at bench train's measured iteration rate, with room for the world's build,
    the registry and a 15 % slack; the profile's fallback when bench train gave no rate."""
    if not bench or not bench.get("iteration_steps_per_s"):
        return profile["fallback_iterations"], {"sized_from": "fallback"}
    it_s = bench["steps_per_iteration"] / bench["iteration_steps_per_s"]
    startup = bench.get("build_s", 0) + 20  # world build, kernel load, MLflow's first writes
    n = int((left_s - startup) / (1.15 * it_s))
    return max(1, min(n, profile["max_iterations"])), {"sized_from": "bench_train", "iteration_s": round(it_s, 3),
                                                       "startup_s": round(startup, 1)}


def train_step(run: Run, bench: dict | None, home: Path) -> dict:
    p = run.profile
    left = run.left() - p["reserve_s"] - 15  # 15 s to copy the policy back
    iterations, sizing = sized_iterations(bench, left, p)
    cfg = home.parent / "walk_expert.json"  # JSON is YAML: no yaml module needed here
    cfg.write_text(json.dumps({"terrains": {"walk": 1.0}, "num_envs": p["train_envs"], "iterations": iterations,
                               "eval_episodes": 0, "env": {"backend": p["backend"], "device": p["device"]}}))
    run.record({"step": "train_plan", "iterations": iterations, "num_envs": p["train_envs"], **sizing})
    return run.step("train_walk", ["stage", "run", "expert", "--config", str(cfg), "--name", "gpu_walk", "--json"],
                    left)


def collect(run: Run, home: Path) -> dict:
    """The trained expert's files into $OUT/walk (the registered artifact; else the work dir's last checkpoint)."""
    dest = run.out / "walk"
    dest.mkdir(exist_ok=True)
    arts = sorted((p for p in home.rglob("policy.pt") if "work" not in p.relative_to(home).parts),
                  key=lambda p: p.stat().st_mtime)
    src = arts[-1].parent if arts else None
    names = ("policy.pt", "curves.csv", "config.json")
    if src is None:
        ckpts = sorted(home.rglob("checkpoint.pt"), key=lambda p: p.stat().st_mtime)
        src, names = (ckpts[-1].parent, ("checkpoint.pt",)) if ckpts else (None, ())
    copied = []
    for name in names:
        if (src / name).is_file():
            shutil.copy2(src / name, dest / name)
            copied.append(name)
    return run.record({"step": "collect", "rc": 0 if "policy.pt" in copied else 1, "files": copied,
                       **({} if "policy.pt" in copied else {"error": "no registered policy: "
                                                             + ("only the last checkpoint" if copied else "nothing")})})


def call1(root: Path, out: Path) -> int:
    entry = verify_part(root, "a")
    line = {"step": "part_a", "rc": 0, "pack": load_manifest(root, "a")["pack"], "bytes": entry["bytes"],
            "python": sys.version.split()[0]}
    if shutil.which("nvidia-smi"):
        q = subprocess.run(["nvidia-smi", "--query-gpu=name,memory.total,driver_version", "--format=csv,noheader"],
                           capture_output=True, text=True, timeout=20)
        line["gpu"] = q.stdout.strip()
    out.mkdir(parents=True, exist_ok=True)
    (out / "call1.jsonl").write_text(json.dumps(line) + "\n")
    print(json.dumps(line), flush=True)
    return 0


def call2(root: Path, out: Path, seconds: float, profile: dict, work: Path) -> int:
    if not (root / "a" / "pack.a").is_file() or not (root / "a" / "manifest.json").is_file():
        print(f"part A is missing ({root / 'a'}): the GPU machine went cold after call 1 and kept nothing. "
              "Run call 1 again, then call 2 within 30 s of its reply.", file=sys.stderr)
        return 3
    site, home = work / "site", work / "home"
    shutil.rmtree(home, ignore_errors=True)
    run = Run(out, seconds, profile, site, home)
    t = time.monotonic()
    manifest = install(root, site)
    run.record({"step": "install", "rc": 0, "seconds": round(time.monotonic() - t, 1), "pack": manifest["pack"],
                "packages": len(manifest["packages"]), "missing_here": manifest.get("missing_here", [])})
    imports_step(run, manifest["packages"])
    bench = bench_steps(run)
    train_step(run, bench, home)
    collect(run, home)
    failed = [s["step"] for s in map(json.loads, (out / "steps.jsonl").read_text().splitlines())
              if "rc" in s and s["rc"] != 0]
    print(f"done in {time.monotonic() - run.t0:.0f} s: $OUT/steps.jsonl, $OUT/log.txt, $OUT/walk/"
          + (f"; failed: {', '.join(failed)}" if failed else ""), flush=True)
    return 4 if failed else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="gpu/device.py", description=__doc__.splitlines()[0])
    ap.add_argument("call", choices=("1", "2"))
    ap.add_argument("--seconds", type=float, default=540, help="call 2's own deadline (under the call's timeout_s)")
    ap.add_argument("--root", type=Path, default=REPO / ".gpu", help="where the carried parts a/ and b/ are")
    ap.add_argument("--out", type=Path, default=Path(os.environ.get("OUT") or REPO / ".gpu" / "out"))
    ap.add_argument("--work", type=Path, default=Path(os.environ.get("PARKOUR_GPU_WORK", "/tmp/parkour-gpu")))
    ap.add_argument("--profile", choices=sorted(PROFILES), default=os.environ.get("PARKOUR_GPU_PROFILE", "gpu"))
    args = ap.parse_args(argv)
    try:
        if args.call == "1":
            return call1(args.root, args.out)
        return call2(args.root, args.out, args.seconds, PROFILES[args.profile], args.work)
    except PartError as e:
        print(f"gpu-check: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
