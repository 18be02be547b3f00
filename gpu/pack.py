"""`make gpu-pack`: the packages of gpu/packages.txt as two carry parts (gpu/parts.py), built here for the GPU machine.

    python3 gpu/pack.py wheels [--out .gpu]      # py3.12 manylinux wheels from PyPI, checked against gpu/wheels.lock
    python3 gpu/pack.py wheels --relock           # after editing packages.txt: download and pin the new sha256s
    python3 gpu/pack.py installed --out DIR       # the emulation's pack: the same list, from this Python's installs

Standard library only, apart from `pip download`. Errors are one line naming the wheel or the part.
"""

from __future__ import annotations

import argparse
import fnmatch
import hashlib
import json
import lzma
import re
import shutil
import signal
import subprocess
import sys
import tarfile
import tempfile
import time
import zipfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from parts import CALL_LIMIT, MIB, PART_NAMES, PartError, part_file, verify_all, write_parts  # noqa: E402

HERE = Path(__file__).resolve().parent
PACKAGES = HERE / "packages.txt"
LOCK = HERE / "wheels.lock"
# warp-clang.so is Warp's CPU compiler only, loaded only if the file exists; CUDA kernels compile through the NVRTC
# inside warp.so. Tests, examples and bytecode are not needed to run.
DROP = ("warp/bin/warp-clang.so", "warp/tests/*", "warp/examples/*", "*/__pycache__/*", "*.pyc")
PLATFORMS = ("manylinux_2_28_x86_64", "manylinux_2_27_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64",
             "manylinux1_x86_64", "manylinux_2_34_x86_64", "manylinux_2_31_x86_64", "manylinux_2_24_x86_64")
TREE_MARGIN = 2 * MIB  # room for the light working tree to grow between the pack and the calls


class PackError(Exception):
    pass


def norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def read_packages(path: Path = PACKAGES) -> dict[str, str]:
    """name -> version, from `name==version` lines."""
    out = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        name, sep, version = line.partition("==")
        if not sep or not version:
            raise PackError(f"{path}:{n}: expected NAME==VERSION, got {line!r}")
        out[norm(name)] = version.strip()
    return out


def wheel_name(filename: str) -> tuple[str, str]:
    """(normalised distribution name, version) of a wheel file name."""
    dist, version = filename.split("-")[:2]
    return norm(dist), version


def download(packages: dict[str, str], dest: Path) -> None:
    """Fetch the missing wheels (pip reuses what `dest` holds); no dependency resolution."""
    have = {wheel_name(p.name) for p in dest.glob("*.whl")}
    want = [f"{n}=={v}" for n, v in packages.items() if (n, v) not in have]
    if not want:
        return
    cmd = [sys.executable, "-m", "pip", "download", "-q", "--no-deps", "--only-binary=:all:", "--python-version",
           "3.12", "--implementation", "cp", *[a for p in PLATFORMS for a in ("--platform", p)], "-d", str(dest), *want]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        last = [ln for ln in proc.stderr.splitlines() if ln.startswith("ERROR")] or proc.stderr.splitlines()[-1:]
        raise PackError(f"pip download: {last[0] if last else 'failed'}")


def checked_wheels(packages: dict[str, str], dest: Path, lock: dict[str, dict] | None,
                   lock_name: str = LOCK.name) -> list[Path]:
    """One wheel per package, each matching the lock's sha256 (when a lock is given)."""
    wheels = {}
    for p in sorted(dest.glob("*.whl")):
        wheels.setdefault(wheel_name(p.name), []).append(p)
    out = []
    for name, version in packages.items():
        found = wheels.get((name, version), [])
        if len(found) != 1:
            what = "missing" if not found else f"found {len(found)} times ({', '.join(p.name for p in found)})"
            raise PackError(f"wheel {name}=={version}: {what} in {dest}")
        if lock is not None:
            entry = lock.get(name)
            if entry is None or entry["version"] != version:
                raise PackError(f"wheel {name}=={version}: not in {lock_name}; run `python3 gpu/pack.py wheels "
                                "--relock` after changing packages.txt")
            digest = hashlib.sha256(found[0].read_bytes()).hexdigest()
            if digest != entry["sha256"] or found[0].name != entry["file"]:
                raise PackError(f"wheel {found[0].name}: sha256 {digest[:12]}… is not the lock's "
                                f"{entry['sha256'][:12]}… ({entry['file']})")
        out.append(found[0])
    return out


def write_lock(wheels: list[Path], path: Path = LOCK) -> None:
    lock = {wheel_name(w.name)[0]: {"version": wheel_name(w.name)[1], "file": w.name,
                                    "sha256": hashlib.sha256(w.read_bytes()).hexdigest()} for w in wheels}
    path.write_text(json.dumps(lock, indent=1, sort_keys=True) + "\n")


def dropped(rel: str) -> bool:
    return any(fnmatch.fnmatch(rel, pat) for pat in DROP)


def unpack_wheel(wheel: Path, stage: Path) -> None:
    """What `pip install --target` does for a wheel we run from: its files, *.data/{purelib,platlib} merged in."""
    with zipfile.ZipFile(wheel) as zf:
        for info in zf.infolist():
            rel = info.filename
            if info.is_dir():
                continue
            parts = rel.split("/")
            if parts[0].endswith(".data"):
                if len(parts) < 3 or parts[1] not in ("purelib", "platlib"):
                    continue  # scripts, headers, data: not needed to import
                rel = "/".join(parts[2:])
            if dropped(rel):
                continue
            dst = stage / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            with zf.open(info) as src, open(dst, "wb") as out:
                shutil.copyfileobj(src, out, 4 * MIB)
            if info.external_attr >> 16 & 0o111:
                dst.chmod(0o755)


def stage_installed(packages: dict[str, str], stage: Path) -> tuple[dict[str, str], list[str]]:
    """Copy this Python's installed files of each package (its RECORD) into `stage`: ({name: version}, missing)."""
    from importlib import metadata

    found, missing = {}, []
    for name in packages:
        try:
            dist = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            missing.append(name)
            continue
        found[name] = dist.version
        for f in dist.files or []:
            src = Path(f.locate())
            rel = str(f).replace("\\", "/")
            if rel.startswith("..") or dropped(rel) or not src.is_file():
                continue
            dst = stage / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    return found, missing


def compress(stage: Path, stream: Path, preset: int) -> None:
    """One tar (sorted names, no owners or times: the same input packs to the same bytes) in one xz stream."""
    def clean(ti: tarfile.TarInfo) -> tarfile.TarInfo:
        ti.uid = ti.gid = 0
        ti.uname = ti.gname = ""
        ti.mtime = 0
        return ti

    with lzma.open(stream, "wb", preset=preset) as xz, tarfile.open(fileobj=xz, mode="w|") as tar:
        for path in sorted(p for p in stage.rglob("*") if p.is_file()):
            tar.add(path, arcname=str(path.relative_to(stage)), filter=clean)


def check_sizes(manifest: dict, tree_bytes: int, limit: int = CALL_LIMIT) -> None:
    """Each part with the light working tree (and a margin for it to grow) under one call's limit."""
    for part in manifest["parts"]:
        total = part["bytes"] + tree_bytes + TREE_MARGIN
        if total > limit:
            raise PartError(f"part {part['name']}: {part['bytes'] / MIB:.1f} MiB + the light working tree "
                            f"{tree_bytes / MIB:.1f} MiB + {TREE_MARGIN // MIB} MiB margin = {total / MIB:.1f} MiB "
                            f"> the {limit / MIB:.0f} MiB a device call carries")


def build(stage: Path, out: Path, info: dict, preset: int, tree_bytes: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="gpu-pack-") as tmp:
        stream = Path(tmp) / "pack.tar.xz"
        t0 = time.perf_counter()
        compress(stage, stream, preset)
        info = {**info, "compress_s": round(time.perf_counter() - t0, 1), "xz_preset": preset,
                "unpacked_bytes": sum(p.stat().st_size for p in stage.rglob("*") if p.is_file())}
        for name in PART_NAMES:
            part_file(out, name).unlink(missing_ok=True)
        manifest = write_parts(stream, out, info)
    verify_all(out)  # what was written reads back with its checksums
    check_sizes(manifest, tree_bytes)
    return manifest


def up_to_date(out: Path, info: dict, preset: int) -> dict | None:
    """The manifest of a pack in `out` made from the same checked wheels, trim and preset, whole: nothing to redo."""
    try:
        manifest = verify_all(out)
    except PartError:
        return None
    same = all(manifest.get(k) == v for k, v in {**info, "xz_preset": preset}.items())
    return manifest if same else None


def staged(args, packages: dict[str, str], stage: Path) -> tuple[dict, int]:
    """Fill `stage` from the wheels (checked against the lock) or from this Python's installs: (info, xz preset)."""
    if args.source == "installed":
        found, missing = stage_installed(packages, stage)
        info = {"source": "installed", "python": f"{sys.version_info.major}.{sys.version_info.minor}",
                "packages": found, "missing_here": missing, "dropped": list(DROP)}
        return info, 0 if args.preset is None else args.preset
    wheels_dir = args.wheels or args.out / "wheels"
    wheels_dir.mkdir(parents=True, exist_ok=True)
    if not args.offline:
        download(packages, wheels_dir)
    lock = None if args.relock else json.loads(args.lock.read_text()) if args.lock.is_file() else {}
    wheels = checked_wheels(packages, wheels_dir, lock, args.lock.name)
    if args.relock:
        write_lock(wheels, args.lock)
    info = {"source": "wheels", "python": "3.12", "packages": packages, "missing_here": [], "dropped": list(DROP)}
    preset = 9 if args.preset is None else args.preset  # 9e: a few % smaller, twice the time
    if args.relock or args.force or up_to_date(args.out, info, preset) is None:
        for w in wheels:
            unpack_wheel(w, stage)
    return info, preset


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="gpu/pack.py", description=__doc__.splitlines()[0])
    ap.add_argument("source", choices=("wheels", "installed"))
    ap.add_argument("--out", type=Path, default=Path(".gpu"), help="the carry folder (parts a/ and b/ go in it)")
    ap.add_argument("--wheels", type=Path, default=None, help="where wheels are kept (default: OUT/wheels)")
    ap.add_argument("--packages", type=Path, default=PACKAGES)
    ap.add_argument("--relock", action="store_true", help="pin the downloaded wheels' sha256 in the lock")
    ap.add_argument("--lock", type=Path, default=LOCK)
    ap.add_argument("--offline", action="store_true", help="no download: the wheels folder must hold them all")
    ap.add_argument("--force", action="store_true", help="rebuild a pack that is up to date")
    ap.add_argument("--preset", type=int, default=None, help="xz preset (default: 9 for wheels, 0 for installed)")
    ap.add_argument("--repo", type=Path, default=Path("."), help="the checkout whose light tree travels with a part")
    args = ap.parse_args(argv)
    from light import travel_bytes

    try:
        packages = read_packages(args.packages)
        args.out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="stage-", dir=args.out) as tmp:  # beside the parts: ignored
            info, preset = staged(args, packages, Path(tmp))
            manifest = up_to_date(args.out, info, preset) if not any(Path(tmp).iterdir()) else None
            if manifest is not None:  # the same wheels, checked: the parts need only fit the tree as it is now
                check_sizes(manifest, travel_bytes(args.repo, light=True))
                print(f"gpu-pack: pack {manifest['pack']} in {args.out} is up to date")
                return 0
            manifest = build(Path(tmp), args.out, info, preset, travel_bytes(args.repo, light=True))
    except (PackError, PartError) as e:
        print(f"gpu-pack: {e}", file=sys.stderr)
        return 1
    sizes = ", ".join(f"part {p['name']} {p['bytes'] / MIB:.1f} MiB" for p in manifest["parts"])
    print(f"gpu-pack: pack {manifest['pack']} in {args.out}: {sizes} ({len(manifest['packages'])} packages, "
          f"{manifest['unpacked_bytes'] / MIB:.0f} MiB unpacked, xz {manifest['compress_s']} s)")
    return 0


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # a stopped pack still removes its staging folder
    sys.exit(main())
