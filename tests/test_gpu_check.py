"""gpu/: the carry pack (parts, manifest, sizes), the light checkout and its restore, the device script's refusals.
The whole flow end to end, and the real pack, are in tests/test_gpu_emulation.py (slow)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "gpu"))

import calls  # noqa: E402
import device  # noqa: E402
import light  # noqa: E402
import pack  # noqa: E402
import parts  # noqa: E402


def _stage(root: Path) -> Path:
    """A small installed tree: incompressible bytes so that the parts' sizes are predictable."""
    for rel, n in (("pkg/__init__.py", 100), ("pkg/lib.so", 300_000), ("other/data.bin", 200_000)):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(os.urandom(n))
    return root


def _pack(tmp_path: Path) -> tuple[Path, dict]:
    out = tmp_path / "carry"
    manifest = pack.build(_stage(tmp_path / "stage"), out, {"packages": {"pkg": "1.0"}}, preset=0, tree_bytes=0)
    return out, manifest


def test_parts_split_evenly_fit_and_install_back(tmp_path):
    out, manifest = _pack(tmp_path)
    a, b = manifest["parts"]
    assert abs(a["bytes"] - b["bytes"]) <= 1 and a["bytes"] + b["bytes"] == manifest["stream"]["bytes"]
    assert 500_000 < manifest["stream"]["bytes"] < 600_000  # random bytes do not compress
    for name in "ab":  # each part travels with the same manifest
        assert json.loads((out / name / "manifest.json").read_text())["pack"] == manifest["pack"]
    target = tmp_path / "site"
    parts.install(out, target)
    for rel in ("pkg/__init__.py", "pkg/lib.so", "other/data.bin"):
        assert (target / rel).read_bytes() == (tmp_path / "stage" / rel).read_bytes()
    assert (target / f".installed-{manifest['pack']}").is_file()
    wrong = {**manifest, "stream": {**manifest["stream"], "sha256": "0" * 64}}
    for name in "ab":  # parts whose own checksums hold, joined into a stream that is not the one packed
        (out / name / "manifest.json").write_text(json.dumps(wrong))
    with pytest.raises(parts.PartError, match="the joined parts fail the stream's sha256"):
        parts.install(out, tmp_path / "site2")


def test_a_part_over_the_call_limit_is_refused_naming_it(tmp_path):
    _, manifest = _pack(tmp_path)
    pack.check_sizes(manifest, tree_bytes=1 << 20)  # 0.3 MiB parts + 1 MiB tree + margin: fine under 64 MiB
    with pytest.raises(parts.PartError, match=r"^part a: .* > the 3 MiB a device call carries"):
        pack.check_sizes(manifest, tree_bytes=1 << 20, limit=3 << 20)


def test_a_damaged_or_stale_part_is_named(tmp_path):
    out, manifest = _pack(tmp_path)
    data = bytearray((out / "b" / "pack.b").read_bytes())
    data[10] ^= 0xFF
    (out / "b" / "pack.b").write_bytes(bytes(data))
    with pytest.raises(parts.PartError, match=r"^part b: .*fails its sha256 check"):
        parts.verify_all(out)
    other = {**manifest, "pack": "0" * 16}
    (out / "b" / "manifest.json").write_text(json.dumps(other))
    with pytest.raises(parts.PartError, match=r"^part b: from pack 0{16}, part a from pack"):
        parts.verify_all(out)
    (out / "a" / "pack.a").unlink()
    with pytest.raises(parts.PartError, match=r"^part a: .*pack.a is missing"):
        parts.verify_part(out, "a")


def _wheel(folder: Path, name: str, version: str, files: dict[str, bytes]) -> Path:
    path = folder / f"{name}-{version}-py3-none-any.whl"
    with zipfile.ZipFile(path, "w") as zf:
        for rel, data in {**files, f"{name}-{version}.dist-info/METADATA": b"Name: " + name.encode()}.items():
            zf.writestr(rel, data)
    return path


def test_wheels_unpack_like_pip_and_drop_the_cpu_compiler(tmp_path):
    w = _wheel(tmp_path, "warp_lang", "1.0", {"warp/__init__.py": b"x", "warp/bin/warp.so": b"so",
                                               "warp/bin/warp-clang.so": b"clang", "warp/tests/t.py": b"t",
                                               "warp_lang-1.0.data/platlib/extra.py": b"e",
                                               "warp_lang-1.0.data/scripts/tool": b"s"})
    stage = tmp_path / "stage"
    pack.unpack_wheel(w, stage)
    got = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file())
    assert got == ["extra.py", "warp/__init__.py", "warp/bin/warp.so", "warp_lang-1.0.dist-info/METADATA"]


def _pack_main(tmp_path: Path, capsys, *extra: str) -> tuple[int, str]:
    rc = pack.main(["wheels", "--offline", "--out", str(tmp_path / "carry"), "--wheels", str(tmp_path / "wh"),
                    "--packages", str(tmp_path / "packages.txt"), "--lock", str(tmp_path / "wheels.lock"),
                    "--repo", str(REPO), *extra])
    return rc, capsys.readouterr().err.strip()


def test_gpu_pack_names_a_missing_wheel_and_a_wrong_checksum(tmp_path, capsys):
    (tmp_path / "wh").mkdir()
    (tmp_path / "packages.txt").write_text("# two\nalpha==1.0\nbeta==2.0\n")
    _wheel(tmp_path / "wh", "alpha", "1.0", {"alpha.py": b"a"})
    assert _pack_main(tmp_path, capsys, "--relock") == (1, "gpu-pack: wheel beta==2.0: missing in "
                                                          f"{tmp_path / 'wh'}")
    beta = _wheel(tmp_path / "wh", "beta", "2.0", {"beta.py": b"b"})
    rc, err = _pack_main(tmp_path, capsys, "--relock")
    assert rc == 0 and set(json.loads((tmp_path / "wheels.lock").read_text())) == {"alpha", "beta"}
    assert _pack_main(tmp_path, capsys)[0] == 0  # the lock holds: the same pack again
    _wheel(tmp_path / "wh", "beta", "2.0", {"beta.py": b"tampered"})
    rc, err = _pack_main(tmp_path, capsys)
    assert rc == 1 and err.startswith(f"gpu-pack: wheel {beta.name}: sha256 ") and "\n" not in err


def test_call_2_without_part_a_stops_at_once_saying_run_call_1_again(tmp_path):
    out, _ = _pack(tmp_path)
    (out / "a" / "pack.a").unlink()  # the machine went cold: call 1's part is gone
    t = time.monotonic()
    proc = subprocess.run([sys.executable, str(REPO / "gpu" / "device.py"), "2", "--root", str(out), "--out",
                           str(tmp_path / "o"), "--work", str(tmp_path / "w")], capture_output=True, text=True)
    assert proc.returncode == 3 and time.monotonic() - t < 10
    assert "part A is missing" in proc.stderr and "Run call 1 again" in proc.stderr
    assert not (tmp_path / "w").exists()  # nothing installed, nothing run


def test_call_1_checks_part_a(tmp_path):
    out, manifest = _pack(tmp_path)
    assert device.main(["1", "--root", str(out), "--out", str(tmp_path / "o")]) == 0
    line = json.loads((tmp_path / "o" / "call1.jsonl").read_text())
    assert line["pack"] == manifest["pack"] and line["rc"] == 0
    (out / "a" / "pack.a").write_bytes(b"short")
    assert device.main(["1", "--root", str(out), "--out", str(tmp_path / "o")]) == 2


def test_a_step_past_its_limit_is_stopped_and_recorded(tmp_path, monkeypatch):
    monkeypatch.setattr(device, "MIN_STEP_S", 1)
    run = device.Run(tmp_path / "out", 60, {**device.PROFILES["emulate"], "reserve_s": 0}, tmp_path / "s",
                     tmp_path / "h")
    t = time.monotonic()
    line = run.step("sleepy", ["-c", "import time; print('{\"partial\": 1}', flush=True); time.sleep(60)"], 2,
                    cli=False)
    assert line["rc"] == -9 and line["error"] == "timed out" and time.monotonic() - t < 15
    assert line["result"] == {"partial": 1}  # what it printed before the limit still counts
    assert json.loads((tmp_path / "out" / "steps.jsonl").read_text())["step"] == "sleepy"


def test_training_is_sized_from_the_measured_rate():
    bench = {"steps_per_iteration": 4096 * 24, "iteration_steps_per_s": 98304.0, "build_s": 10}  # 1 s/iteration
    n, info = device.sized_iterations(bench, 300, device.PROFILES["gpu"])
    assert n == int((300 - 30) / 1.15) and info["iteration_s"] == 1.0
    assert device.sized_iterations(None, 300, device.PROFILES["gpu"])[0] == 50
    assert device.sized_iterations(bench, 10, device.PROFILES["gpu"])[0] == 1


@pytest.fixture
def clone(tmp_path):
    """A throwaway clone of the project, to light and restore (never the shared checkout)."""
    path = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", "--no-hardlinks", str(REPO), str(path)], check=True)
    return path


def _index(repo: Path) -> str:
    return subprocess.run(["git", "-C", str(repo), "ls-files", "-s"], capture_output=True, text=True).stdout


def test_light_then_restore_gives_the_index_back_exactly(clone):
    (clone / "checkpoints" / "README.md").write_text("staged change\n")
    subprocess.run(["git", "-C", str(clone), "add", "checkpoints/README.md"], check=True)
    index, exclude = _index(clone), (clone / ".git" / "info" / "exclude").read_text()
    light.light(clone, minutes=None)
    assert light.is_light(clone) and "checkpoints/" not in _index(clone)
    travelling = light.travel_files(clone, light=False)
    assert not [p for p in travelling if p.startswith(("checkpoints/", "experiments/"))]
    assert light.travel_bytes(clone, light=False) < 8 << 20
    with pytest.raises(light.LightError, match="already light"):
        light.light(clone, minutes=None)
    light.restore(clone)
    assert _index(clone) == index and (clone / ".git" / "info" / "exclude").read_text() == exclude
    assert (clone / "checkpoints" / "README.md").read_text() == "staged change\n"
    assert light.restore(clone).startswith("restore: nothing")


def test_run_restores_when_the_command_fails_and_the_watchdog_on_its_own(clone):
    index = _index(clone)
    assert light.run(clone, ["sh", "-c", "git ls-files checkpoints | wc -l | grep -qx 0 && exit 7"]) == 7
    assert _index(clone) == index and not light.is_light(clone)
    light.light(clone, minutes=0.03)
    for _ in range(100):
        if not light.is_light(clone):
            break
        time.sleep(0.2)
    assert not light.is_light(clone) and _index(clone) == index


def test_gpu_check_refuses_a_heavy_call_and_prints_calls_that_fit_the_tool(clone, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(calls, "CALL_LIMIT", 4 << 20)  # a 4 MiB call: the same check, with a small heavy file
    carry = clone / ".gpu"
    pack.build(_stage(tmp_path / "stage"), carry, {"packages": {}}, preset=0, tree_bytes=0)
    heavy = clone / "checkpoints" / "big.bin"  # tracked, so it travels unless the checkout is light
    heavy.write_bytes(os.urandom(5 << 20))
    subprocess.run(["git", "-C", str(clone), "add", "checkpoints/big.bin"], check=True)
    with pytest.raises(parts.PartError, match=r"^part a: call 1 would carry .* > 4 MiB \(the checkout is not light"):
        calls.preflight(clone)
    assert calls.check(clone, 540, minutes=None) == 0
    printed = capsys.readouterr().out.splitlines()
    made = [json.loads(ln.split(": ", 1)[1]) for ln in printed if ln.startswith("call ")]
    assert made == [*calls.calls(540), calls.calls(400)[1]]  # call 1, call 2, call 2 after a cold restart
    for call in made:
        assert len(call["command"]) <= 2000 and len(call["carry"]) <= 8 and call["timeout_s"] <= 600
        ignored = subprocess.run(["git", "-C", str(clone), "check-ignore", "-q", *call["carry"]])
        assert ignored.returncode == 0  # carry takes ignored paths only
    light.restore(clone)
    assert "checkpoints/big.bin" in _index(clone)


def test_the_pack_list_holds_nothing_the_image_has():
    image = {pack.norm(ln) for ln in (REPO / "gpu" / "image.txt").read_text().splitlines() if ln[:1] != "#"}
    listed = pack.read_packages()
    assert not set(listed) & image and {"warp-lang", "mujoco-warp", "mujoco", "mlflow-skinny"} <= set(listed)
    lock = json.loads((REPO / "gpu" / "wheels.lock").read_text())
    assert {n: e["version"] for n, e in lock.items()} == listed  # the lock pins exactly the list


def test_the_tracked_tree_fits_one_device_call_as_it_is():
    """Every clone carries it, and a device call sends the checkout: it stays well under the call's limit."""
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    names = subprocess.run(["git", "-C", str(REPO), "ls-files", "-z"], capture_output=True, check=True).stdout
    size = sum((REPO / n).stat().st_size for n in names.decode().split("\0") if n and (REPO / n).is_file())
    assert size < parts.CALL_LIMIT * 0.75, f"tracked files: {size / parts.MIB:.1f} MiB"
