"""`parkour video`: MuJoCo's renderer (EGL, headless) following one env's robot; contact sheets and mp4 files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sim.render import contact_sheet, write_video
from tests.test_stage_evaluate import stand_here, tiny_expert  # noqa: F401  (stand_here: a fixture)


@pytest.fixture(scope="module")
def expert_dir(tmp_path_factory) -> Path:
    return tiny_expert(tmp_path_factory.mktemp("video"))


def test_the_camera_follows_the_robot_and_sees_its_legs():
    from sim.model import build_model
    from sim.render import Recorder, View
    from sim.robot import anymal_d

    robot = anymal_d()
    model, index = build_model(robot)
    rec = Recorder(model, 160, 120, View(distance=2.0, azimuth=90.0, elevation=-10.0))
    q = model.qpos0.copy()
    q[2] = 0.6
    q[index.joint_qpos] = robot.default_pose()
    stand = rec.frame(q)
    assert stand.shape == (120, 160, 3) and stand.std() > 10  # robot and ground, not one colour
    moved = q.copy()
    moved[0] += 3.0  # the camera moves with the base: the same picture
    assert np.abs(rec.frame(moved).astype(int) - stand).mean() < 2.0
    folded = q.copy()
    folded[index.joint_qpos] += 1.0  # every joint bent: the legs look different
    assert np.abs(rec.frame(folded).astype(int) - stand).mean() > 2.0
    rec.close()


def test_contact_sheet_rows_and_the_mp4_reads_back(tmp_path):
    import cv2

    frames = [np.full((8, 10, 3), 40 * k, np.uint8) for k in range(5)]
    sheet = contact_sheet(frames, columns=2)
    assert sheet.shape == (24, 20, 3)
    assert sheet[0, 10, 0] == 40 and sheet[16, 0, 0] == 160 and sheet[16, 10].max() == 0  # padded black
    video = tmp_path / "x.mp4"
    write_video([np.full((63, 64, 3), 30 * k, np.uint8) for k in range(6)], str(video), fps=25.0)  # odd height
    cap = cv2.VideoCapture(str(video))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 6 and cap.get(cv2.CAP_PROP_FPS) == 25.0
    ok, last = cap.read()
    assert ok and last.shape == (64, 64, 3)
    # H.264 with 4:2:0 chroma: what a browser's <video> plays (OpenCV's own mp4v is MPEG-4 part 2, which none do);
    # the stream line of `ffmpeg -i` names both (the bundled ffmpeg ships no ffprobe)
    import re
    import subprocess

    from sim.render import ffmpeg_exe

    probe = subprocess.run([ffmpeg_exe(), "-hide_banner", "-i", str(video)], capture_output=True, text=True)
    assert re.search(r"Video: h264\b.*\byuv420p", probe.stderr), probe.stderr


def test_videos_need_no_system_ffmpeg(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # nothing on PATH: the encoder comes from the pip package
    monkeypatch.delenv("IMAGEIO_FFMPEG_EXE", raising=False)
    video = tmp_path / "y.mp4"
    write_video([np.full((32, 32, 3), 50 * k, np.uint8) for k in range(3)], str(video), fps=10.0)
    assert video.stat().st_size > 100


def test_cli_video_follows_one_episode_to_its_end(expert_dir, tmp_path):
    import cv2

    from orchestrator.cli import app

    out = tmp_path / "sheet.png"
    res = CliRunner().invoke(app, ["video", str(expert_dir), "--terrain", "walk", "--difficulty", "0", "--out",
                                   str(out), "--frames", "4", "--max-seconds", "0.3", "--view", "side"])
    assert res.exit_code == 0, res.output
    assert "cut after 0.3 s" in res.output and "(8 frames)" in res.output  # every 2nd of 15 steps
    assert cv2.imread(str(out)).shape == (360, 4 * 480, 3)
    assert not list(tmp_path.glob(".*partial*"))


def test_cli_video_ends_with_the_episode(expert_dir, tmp_path, stand_here):
    from orchestrator.cli import app

    out = tmp_path / "v.mp4"
    res = CliRunner().invoke(app, ["video", str(expert_dir), "--terrain", stand_here, "--difficulty", "0",
                                   "--out", str(out), "--max-seconds", "5"])
    assert res.exit_code == 0, res.output
    # t* = 1 s on this terrain, the episode 1 s more: it ends by then (earlier only with a fall)
    outcome, seconds = res.stdout.split(": ")[1].split(" after ")[0], float(res.stdout.split(" after ")[1][:3])
    assert (outcome in ("success", "timeout") and seconds == 2.0) or (outcome == "fell" and seconds < 2.0)
    assert out.stat().st_size > 1000


def test_cli_video_refuses_bad_input_in_one_line(expert_dir, tmp_path):
    from orchestrator.cli import app

    runner = CliRunner()
    res = runner.invoke(app, ["video", str(expert_dir), "--terrain", "walk", "--out", str(tmp_path / "x.gif")])
    assert res.exit_code != 0 and "--out" in res.output and ".mp4" in res.output
    res = runner.invoke(app, ["video", str(expert_dir), "--terrain", "no_such_terrain", "--out",
                              str(tmp_path / "x.png")])
    error = [line for line in res.output.strip().splitlines() if not line.startswith("video: ")]  # not progress
    assert res.exit_code != 0 and "no_such_terrain" in res.output and len(error) == 1
    res = runner.invoke(app, ["video", str(expert_dir), "--terrain", "walk", "--env-index", "9", "--out",
                              str(tmp_path / "x.png")])
    assert res.exit_code != 0 and "env index 9" in res.output
    assert list(tmp_path.iterdir()) == []
