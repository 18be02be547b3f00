"""`make gpu-check` end to end here (gpu/emulate.py: the two device calls on mujoco.batch and the CPU, a Python
without the venv, the install from the parts) and the real pack's sizes. Slow: minutes each."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "gpu"))

import emulate  # noqa: E402
import light  # noqa: E402
import pack  # noqa: E402
import parts  # noqa: E402

pytestmark = pytest.mark.slow


def test_the_two_calls_run_here_end_to_end(tmp_path):
    summary = emulate.emulate(tmp_path)
    assert summary["call1"]["rc"] == 0 and summary["image_distributions"] > 50
    steps = summary["call2"]["steps"]
    assert list(steps) == ["install", "imports", "compare_backends",
                           *[f"bench_env_{o}_{n}" for n in (8, 16, 32) for o in ("expert", "student")],
                           "bench_train", "train_plan", "train_walk", "collect"]
    assert {s: rc for s, rc in steps.items() if rc} == {"compare_backends": 1}  # no Warp here, said so
    out = Path(summary["call2"]["out"])
    lines = {s["step"]: s for s in map(json.loads, (out / "steps.jsonl").read_text().splitlines())}
    assert lines["bench_train"]["result"]["backend"] == "batch"
    assert lines["train_plan"]["sized_from"] == "bench_train" and 1 <= lines["train_plan"]["iterations"] <= 3
    assert sorted(p.name for p in (out / "walk").iterdir()) == ["config.json", "curves.csv", "policy.pt"]
    assert summary["evaluation"]["episodes"] == 2 and 0 <= summary["evaluation"]["success_rate"] <= 1
    assert summary["cold"]["rc"] == 3 and "Run call 1 again" in summary["cold"]["message"]


def _real_pack(tmp_path: Path) -> Path:
    """The pack `make gpu-pack` built (.gpu), else one built now from PyPI (tens of minutes on 2 busy cores)."""
    built = REPO / ".gpu"
    if (built / "a" / "manifest.json").is_file() and parts.load_manifest(built, "a")["source"] == "wheels":
        return built
    out = tmp_path / "carry"
    wheels = built / "wheels" if (built / "wheels").is_dir() else tmp_path / "wheels"
    assert pack.main(["wheels", "--out", str(out), "--wheels", str(wheels), "--repo", str(REPO)]) == 0
    return out


def test_the_real_pack_fits_two_calls_and_holds_a_cuda_only_warp(tmp_path):
    root = _real_pack(tmp_path)
    manifest = parts.verify_all(root)
    assert manifest["packages"] == pack.read_packages()
    pack.check_sizes(manifest, light.travel_bytes(REPO, light=True))  # each part with the light tree <= 64 MiB
    assert manifest["stream"]["bytes"] > parts.CALL_LIMIT  # why it takes two calls
    joined = parts._Joined([parts.part_file(root, n) for n in parts.PART_NAMES])
    with tarfile.open(fileobj=joined, mode="r|xz") as tar:
        names = {m.name for m in tar}
    assert "warp/bin/warp.so" in names and "warp/bin/warp-clang.so" not in names
    assert {"mujoco_warp/__init__.py", "mlflow/__init__.py", "rsl_rl/__init__.py"} <= names
    assert not [n for n in names if n.startswith("warp/tests/") or "__pycache__" in n]


def test_the_real_pack_imports_under_python_3_12(tmp_path):
    """Warp without its CPU compiler, MuJoCo Warp and the rest import from the installed parts under 3.12 -S, with
    the image's numpy, absl-py and etils stand-ins (py3.12 wheels) beside them."""
    py312 = _python312()
    if py312 is None:
        pytest.skip("no python3.12 here")
    root = _real_pack(tmp_path)
    parts.install(root, tmp_path / "site")
    image = tmp_path / "image"
    wheels = tmp_path / "image_wheels"
    wheels.mkdir()
    pack.download({"numpy": "2.4.6", "absl-py": "2.5.1", "etils": "1.15.0", "fsspec": "2026.9.0",
                   "typing-extensions": "4.16.0", "zipp": "4.1.2"}, wheels)
    for w in wheels.glob("*.whl"):
        pack.unpack_wheel(w, image)
    code = "import warp, mujoco, mujoco_warp, pydantic, trimesh, git, embreex; print(warp.__version__)"
    proc = subprocess.run([py312, "-S", "-c", code], capture_output=True, text=True,
                          env={"PYTHONPATH": f"{tmp_path / 'site'}:{image}", "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr[-600:]
    assert proc.stdout.strip().splitlines()[-1] == manifest_version(root, "warp-lang")


def _python312() -> str | None:
    """A python3.12 that runs (a pyenv shim does not when 3.12 is not among pyenv's global versions)."""
    found = [shutil.which("python3.12"), *map(str, sorted(Path.home().glob(".pyenv/versions/3.12*/bin/python3.12"))),
             "/usr/bin/python3.12"]
    for py in filter(None, found):
        if subprocess.run([py, "-S", "-c", "pass"], capture_output=True).returncode == 0:
            return py
    return None


def manifest_version(root: Path, name: str) -> str:
    return parts.load_manifest(root, "a")["packages"][name]
