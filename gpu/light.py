"""Make the checkout light enough to travel to the GPU machine, and put it back.

A device call sends the session's checkout: its tracked files, its untracked files git does not ignore, and the
carried paths, 64 MiB in all. checkpoints/ and experiments/ (~40 MB) are tracked, so for the calls they are taken
out of the index (the files stay on disk, untouched) and ignored through .git/info/exclude; `restore` puts the saved
index entries back exactly (staged content included) and drops the exclude lines.

    python3 gpu/light.py light [--minutes 30]   # before call 1; a watchdog restores on its own after the minutes
    python3 gpu/light.py restore                # after call 2 (or after a failed call): idempotent
    python3 gpu/light.py run -- CMD...          # light, CMD, restore, whatever CMD does (tests, scripted use)
    python3 gpu/light.py status                 # light or not, and the MiB that would travel

While light, `git status` shows the two folders as deleted and untracked: commit only with paths
(`git commit -- PATHS`), never `git commit -a`, until `restore`.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

HEAVY = ("checkpoints", "experiments")
MARK = "# parkour gpu-light: remove with `make gpu-restore`"
STATE = Path(".gpu") / "light.json"


class LightError(Exception):
    pass


def git(repo: Path, *args: str, stdin: bytes | None = None) -> bytes:
    for attempt in range(60):  # another engineer's commit may hold the index for a moment
        proc = subprocess.run(["git", "-C", str(repo), *args], input=stdin, capture_output=True)
        if proc.returncode == 0:
            return proc.stdout
        if b"index.lock" not in proc.stderr:
            break
        time.sleep(1)
    raise LightError(f"git {' '.join(args[:3])}: {proc.stderr.decode(errors='replace').strip().splitlines()[-1:]}")


def _heavy(path: str) -> bool:
    return path.split("/", 1)[0] in HEAVY


def travel_files(repo: Path, light: bool) -> list[str]:
    """What a device call sends of the checkout (carry aside): tracked files, untracked files git does not ignore,
    and shared/; with `light`, as it will be once `light` has run."""
    names = git(repo, "ls-files", "-z", "--cached", "--others", "--exclude-standard").split(b"\0")
    out = sorted({n.decode() for n in names if n})
    if light:
        out = [p for p in out if not _heavy(p)]
    shared = Path(repo) / "shared"
    if shared.is_dir():
        out = sorted(set(out) | {str(p.relative_to(repo)) for p in shared.rglob("*") if p.is_file()})
    return out


def travel_bytes(repo: Path, light: bool) -> int:
    repo = Path(repo)
    return sum((repo / p).stat().st_size for p in travel_files(repo, light)
               if (repo / p).is_file() and not (repo / p).is_symlink())


def _exclude_file(repo: Path) -> Path:
    rel = git(repo, "rev-parse", "--git-path", "info/exclude").decode().strip()
    return (Path(repo) / rel) if not os.path.isabs(rel) else Path(rel)


def _set_exclude(repo: Path, on: bool) -> None:
    path = _exclude_file(repo)
    lines = _without_block(path)
    if on:
        lines += [MARK, *(f"/{h}/" for h in HEAVY)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + ("\n" if lines else ""))


def _without_block(path: Path) -> list[str]:
    lines = path.read_text().splitlines() if path.is_file() else []
    out, skip = [], 0
    for ln in lines:
        if ln == MARK:
            skip = len(HEAVY)
            continue
        if skip and ln in {f"/{h}/" for h in HEAVY}:
            skip -= 1
            continue
        out.append(ln)
    return out


@contextlib.contextmanager
def _locked(repo: Path):
    (Path(repo) / ".gpu").mkdir(exist_ok=True)
    with open(Path(repo) / ".gpu" / "light.lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        yield


def is_light(repo: Path) -> bool:
    return (Path(repo) / STATE).is_file()


def light(repo: Path, minutes: float | None = 30) -> str:
    """Take HEAVY out of the index and ignore it; start the watchdog that restores after `minutes`."""
    repo = Path(repo)
    with _locked(repo):
        if is_light(repo):
            raise LightError(f"already light ({STATE} exists): `make gpu-restore` first, or go on with the calls")
        entries = git(repo, "ls-files", "-s", "-z", "--", *HEAVY)
        (repo / STATE).write_text(json.dumps({"entries": entries.decode(), "since": time.time(), "watchdog": None}))
        paths = b"".join(e.split(b"\t", 1)[1] + b"\0" for e in entries.split(b"\0") if e)
        git(repo, "update-index", "--force-remove", "-z", "--stdin", stdin=paths)
        _set_exclude(repo, True)
        if minutes:
            log = open(repo / ".gpu" / "light-watchdog.log", "a")
            proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "watchdog", "--repo", str(repo),
                                     "--after", str(minutes * 60)], start_new_session=True, stdout=log, stderr=log,
                                    stdin=subprocess.DEVNULL)
            state = json.loads((repo / STATE).read_text())
            (repo / STATE).write_text(json.dumps({**state, "watchdog": proc.pid}))
    return f"light: {', '.join(h + '/' for h in HEAVY)} out of the index and ignored; " \
           f"{travel_bytes(repo, light=False) / (1 << 20):.1f} MiB travel now" + \
           (f"; restored on its own in {minutes:g} min" if minutes else "")


def restore(repo: Path, from_watchdog: bool = False) -> str:
    """Put the saved index entries back (those nobody re-added meanwhile) and drop the exclude lines."""
    repo = Path(repo)
    with _locked(repo):
        if not is_light(repo):
            _set_exclude(repo, False)  # a half-finished light leaves at most these lines
            return "restore: nothing to restore (not light)"
        state = json.loads((repo / STATE).read_text())
        entries = [e for e in state["entries"].encode().split(b"\0") if e]
        now = set(git(repo, "ls-files", "-z", "--", *HEAVY).split(b"\0"))
        todo = b"".join(e + b"\0" for e in entries if e.split(b"\t", 1)[1] not in now)
        if todo:
            git(repo, "update-index", "-z", "--index-info", stdin=todo)
        _set_exclude(repo, False)
        back = set(git(repo, "ls-files", "-z", "--", *HEAVY).split(b"\0"))
        if missing := [e for e in entries if e.split(b"\t", 1)[1] not in back]:
            raise LightError(f"restore: {len(missing)} of {len(entries)} saved index entries not back; {STATE} kept "
                             "for a retry")
        (repo / STATE).unlink()
        pid = state.get("watchdog")
        if pid and not from_watchdog and _is_our_watchdog(pid):
            os.kill(pid, signal.SIGTERM)
    return f"restore: {len(entries)} index entries of {', '.join(h + '/' for h in HEAVY)} back, exclude lines gone"


def _is_our_watchdog(pid: int) -> bool:
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False
    return any(c.endswith(b"light.py") for c in cmd) and b"watchdog" in cmd


def watchdog(repo: Path, after: float) -> None:
    """Restore after `after` seconds, or at once on SIGTERM/SIGHUP/SIGINT (the trap)."""
    def handler(signum, frame):
        raise SystemExit(0)

    for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):
        signal.signal(sig, handler)
    try:
        time.sleep(after)
    finally:
        print(f"{time.strftime('%H:%M:%S')} watchdog: {restore(repo, from_watchdog=True)}", flush=True)


def run(repo: Path, cmd: list[str]) -> int:
    """Light, run `cmd`, restore: also when `cmd` fails or this process is told to stop."""
    print(light(repo, minutes=None), file=sys.stderr)
    def stop(signum, frame):
        raise KeyboardInterrupt

    previous = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        return subprocess.call(cmd, cwd=repo)
    except KeyboardInterrupt:
        return 130
    finally:
        print(restore(repo), file=sys.stderr)
        for s, h in previous.items():
            signal.signal(s, h)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="gpu/light.py", description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("light", "restore", "run", "status", "watchdog"))
    ap.add_argument("cmd", nargs="*", help="with run: the command")
    ap.add_argument("--repo", type=Path, default=Path("."))
    ap.add_argument("--minutes", type=float, default=30, help="with light: restore on its own after (0: never)")
    ap.add_argument("--after", type=float, default=1800, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    try:
        if args.action == "light":
            print(light(args.repo, args.minutes or None))
        elif args.action == "restore":
            print(restore(args.repo))
        elif args.action == "run":
            return run(args.repo, args.cmd)
        elif args.action == "watchdog":
            watchdog(args.repo, args.after)
        else:
            state = "light" if is_light(args.repo) else "not light"
            print(f"{state}: {travel_bytes(args.repo, light=False) / (1 << 20):.1f} MiB travel now, "
                  f"{travel_bytes(args.repo, light=True) / (1 << 20):.1f} MiB once light")
    except LightError as e:
        print(f"gpu-light: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
