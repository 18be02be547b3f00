"""`make gpu-emulate`: the whole GPU check here, no device: the same two call commands, run the way the device runs
them, on mujoco.batch and the CPU.

What is the same as on the GPU machine: the command strings of gpu/calls.py, the tree that travels (copied: the
light checkout's files), the parts in .gpu/a and .gpu/b (a pack built the same way, from this venv's installed
packages; warp-lang and mujoco-warp are not installed here, so the compare-backends step fails and says so), the
install from the parts with the standard library, and a Python without the project's venv: the venv's base
interpreter with -S, seeing only a stand-in of the machine's image (the packages of gpu/image.txt, linked from the
venv). Call 2 runs with PARKOUR_GPU_PROFILE=emulate (toy sizes); its policy is then evaluated here.

    python3 gpu/emulate.py [--work DIR] [--keep]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import light  # noqa: E402
from calls import calls  # noqa: E402
from pack import main as pack_main  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parent


def norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def image_names() -> set[str]:
    return {norm(ln) for ln in (HERE / "image.txt").read_text().splitlines() if ln.strip() and ln[0] != "#"}


def image_standin(base: Path) -> int:
    """Link the venv's files of the image's distributions into `base`: whole top-level entries where no other
    distribution shares them, file by file where one does (a namespace like google/). Returns the count."""
    from importlib import metadata

    site = Path(sysconfig.get_paths()["purelib"])
    wanted, others = {}, set()
    for dist in metadata.distributions():
        files = [str(f) for f in dist.files or [] if not str(f).startswith("..")]
        if norm(dist.metadata["Name"] or "") in image_names():
            wanted.setdefault(norm(dist.metadata["Name"]), files)
        else:
            others |= {f.split("/", 1)[0] for f in files}
    base.mkdir(parents=True, exist_ok=True)
    for files in wanted.values():
        for f in files:
            top = f.split("/", 1)[0]
            rel = top if top not in others else f
            src, dst = site / rel, base / rel
            if dst.exists() or dst.is_symlink() or not src.exists():
                continue
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.symlink_to(src)
    return len(wanted)


def travelling_copy(dest: Path) -> int:
    """The files a call would send once the checkout is light, copied to `dest`."""
    files = light.travel_files(REPO, light=True)
    for rel in files:
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel, follow_symlinks=False)
    return len(files)


def device_env(work: Path, out: Path) -> dict:
    """The machine as the command sees it: `python3` is a Python without the venv, $OUT an empty folder."""
    bin_dir = work / "bin"
    bin_dir.mkdir(exist_ok=True)
    base_python = Path(sys.base_prefix) / "bin" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    shim = bin_dir / "python3"
    shim.write_text(f'#!/bin/sh\nexec {base_python} -S "$@"\n')
    shim.chmod(0o755)
    out.mkdir(parents=True, exist_ok=True)
    keep = {k: v for k, v in os.environ.items() if k in ("HOME", "LANG", "TMPDIR", "USER")}
    return {**keep, "PATH": f"{bin_dir}:/usr/bin:/bin", "PYTHONPATH": str(work / "image"), "OUT": str(out),
            "PARKOUR_GPU_PROFILE": "emulate", "PARKOUR_GPU_WORK": str(work / "device"), "MUJOCO_GL": "egl"}


def device_call(n: int, tree: Path, pack: Path, work: Path, tag: str = "") -> tuple[int, str, Path]:
    """Call n as the device runs it: its carry put in the tree, its command run by bash in the tree's root."""
    call = calls(540)[n - 1]
    for carry in call["carry"]:
        shutil.rmtree(tree / carry, ignore_errors=True)
        shutil.copytree(pack / Path(carry).name, tree / carry)
    out = work / f"out{n}{tag}"
    shutil.rmtree(out, ignore_errors=True)
    proc = subprocess.run(["bash", "-c", call["command"]], cwd=tree, env=device_env(work, out), capture_output=True,
                          text=True, timeout=call["timeout_s"])
    return proc.returncode, proc.stdout + proc.stderr, out


def evaluate_here(walk: Path, episodes: int) -> dict:
    """The returned policy, evaluated by the project's own CLI (the venv) on the CPU."""
    proc = subprocess.run([sys.executable, "-m", "orchestrator.cli", "evaluate", str(walk), "--terrain", "walk",
                           "--difficulty", "0.1", "--episodes", str(episodes), "--json"], cwd=REPO,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"evaluate {walk}: {proc.stderr.strip()[-300:]}")
    return json.loads(proc.stdout)[0]


def emulate(work: Path, episodes: int = 2) -> dict:
    """Pack, call 1, call 2 and the evaluation here; the machine going cold (part A gone) on the side. A summary."""
    pack = work / "pack"
    if pack_main(["installed", "--out", str(pack), "--repo", str(REPO)]) != 0:
        raise RuntimeError("the emulation's pack failed (message above)")
    summary = {"image_distributions": image_standin(work / "image")}
    tree = work / "tree"
    shutil.rmtree(tree, ignore_errors=True)
    summary["files_travelling"] = travelling_copy(tree)
    rc, text, out1 = device_call(1, tree, pack, work)
    summary["call1"] = {"rc": rc, "lines": (out1 / "call1.jsonl").read_text().splitlines() if rc == 0 else text}
    if rc != 0:
        raise RuntimeError(f"call 1 exited {rc}: {text.strip()[-400:]}")
    rc, text, out2 = device_call(2, tree, pack, work)
    steps = [json.loads(ln) for ln in (out2 / "steps.jsonl").read_text().splitlines()] \
        if (out2 / "steps.jsonl").is_file() else []
    summary["call2"] = {"rc": rc, "steps": {s["step"]: s.get("rc") for s in steps}, "out": str(out2)}
    failed = {s["step"]: s.get("error") for s in steps if "rc" in s and s["rc"] != 0}
    # no Warp here: compare-backends must fail, and say why; every other step must pass
    if rc not in (0, 4) or set(failed) != {"compare_backends"} or "mujoco_warp" not in failed["compare_backends"]:
        raise RuntimeError(f"call 2 exited {rc}; failed steps {failed or 'none'}: {text.strip()[-300:]}")
    summary["evaluation"] = evaluate_here(out2 / "walk", episodes)
    shutil.rmtree(tree / ".gpu" / "a")  # the machine went cold between the calls
    rc, text, _ = device_call(2, tree, pack, work, tag="_cold")
    summary["cold"] = {"rc": rc, "message": text.strip().splitlines()[-1] if text.strip() else ""}
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="gpu/emulate.py", description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=None, help="scratch folder (default: a temporary one)")
    ap.add_argument("--keep", action="store_true", help="keep the scratch folder")
    args = ap.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="gpu-emulate-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        print(json.dumps(emulate(work.resolve()), indent=1))
    except (RuntimeError, subprocess.TimeoutExpired, OSError) as e:
        print(f"gpu-emulate: {e}", file=sys.stderr)
        return 1
    finally:
        if not args.keep and args.work is None:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
