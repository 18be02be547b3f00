"""`parkour report`: one self-contained HTML page, rendered in headless Chromium (Debian's `chromium`) and read back."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from orchestrator.context import WorkerContext
from stages.base import InputArtifact
from tests.test_stage_evaluate import tiny_expert, tiny_student

CHROMIUM = shutil.which("chromium")
CHECKPOINTS = Path(__file__).resolve().parents[1] / "checkpoints"
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="needs headless Chromium, not on PATH "
                                    "(apt-get install chromium; .ci/run installs it and runs these)")


def chromium(page: Path, *args: str) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                               "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
                               f"--user-data-dir={profile}", *args, page.resolve().as_uri()],
                              capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """A report over a tiny expert, a tiny depth student, a committed expert (with its lineage) and their
    evaluation."""
    from orchestrator.cli import app
    from stages.evaluate.config import EvaluateConfig
    from stages.evaluate.stage import EvaluateStage

    root = tmp_path_factory.mktemp("report")
    arts = root / "arts"
    arts.mkdir()
    expert = tiny_expert(root)
    student = tiny_student(root, expert)
    (arts / "tiny_expert").symlink_to(expert)
    (arts / "tiny_student").symlink_to(student)
    (arts / "lt_expert_tables").symlink_to(CHECKPOINTS / "lt_expert_tables")
    inputs = [InputArtifact(n, 0, "policy", arts / n) for n in ("tiny_expert", "tiny_student")]
    cfg = EvaluateConfig(terrains=["walk", "tables"], episodes=4, num_envs=4, difficulty=0.1)
    out = EvaluateStage(cfg).run(WorkerContext(root / "wd", {"policies": inputs}, 1))
    (arts / "evaluate").symlink_to(out.path)
    res = CliRunner().invoke(app, ["report", str(arts), "--out", str(root / "report")])
    assert res.exit_code == 0, res.output
    assert "report: watching tiny_student on walk" in res.stderr  # it says what it is doing
    return root / "report"


def test_the_page_is_self_contained(report):
    text = (report / "report.html").read_text()
    assert not re.search(r'(src|href)="(?!data:)', text)  # every picture and video inlined
    assert "<script" not in text


@needs_chromium
def test_chromium_renders_the_heat_map_lineage_curves_videos_and_depth_view(report):
    done = chromium(report / "report.html", "--dump-dom")
    assert done.returncode == 0, done.stderr[-2000:]
    dom = done.stdout
    assert "<h2>Success rate (%): evaluate</h2>" in dom
    assert "4 roll-outs a cell" in dom and "95 % Wilson interval" in dom and "walk 0.1, tables 0.1" in dom
    cells = re.findall(r'<td class="c" style="background:(#[0-9a-f]{6})" title="(\d+) of 4 roll-outs on (\d+) '
                       r'courses">', dom)
    assert len(cells) == 4 and all(int(c[2]) == 4 for c in cells)  # 2 policies x 2 terrains, 4 courses each
    assert re.search(r"<small>\d+–\d+</small>", dom)  # intervals under the rates
    assert "Policies and their lineage" in dom and "lt_expert_tables@v1" not in dom.split("lineage")[0]
    assert "expert stage `expert_tables`" in dom  # the committed expert's lineage.json
    assert 'alt="curves of lt_expert_tables"' in dom and "training success" not in dom  # a picture, not text
    assert len(re.findall(r'<video [^>]*src="data:video/mp4;base64,', dom)) == 3  # one per policy
    assert 'alt="depth view of tiny_student"' in dom and 'alt="depth view of tiny_expert"' not in dom


@needs_chromium
def test_a_screenshot_shows_the_page(report, tmp_path):
    import cv2

    shot = tmp_path / "report.png"
    done = chromium(report / "report.html", f"--screenshot={shot}", "--window-size=1300,1800",
                    "--hide-scrollbars")
    assert done.returncode == 0 and shot.is_file(), done.stderr[-2000:]
    img = cv2.imread(str(shot))
    assert img.shape[:2] == (1800, 1300)
    green = ((img[:, :, 1].astype(int) - img[:, :, 2]) > 30).mean()  # the heat-map's cells and the curves
    assert img.std() > 20 and green > 0.0005


def test_the_table_separates_imported_from_trained_and_explains_an_experts_zero(tmp_path):
    """The committed tables expert never learned its skill (its training ended at 0 %): its 0 % on tables comes
    with the range it trained on and how its training ended, and the imported column is marked as such."""
    from stages.evaluate.config import EvaluateConfig
    from stages.policy import trained_env
    from stages.evaluate.stage import EvaluateStage

    dirs = [CHECKPOINTS / "lt_expert_tables", CHECKPOINTS / "lt_expert_climb"]
    inputs = [InputArtifact("lt_expert_tables", 1, "expert", dirs[0], ("tables",),
                            metadata={"imported_from": "checkpoints/lt_expert_tables"}),
              InputArtifact("expert_climb", 1, "expert", dirs[1], ("climb",))]
    cfg = EvaluateConfig(terrains=["tables"], episodes=4, num_envs=4, difficulty=0.15, env=trained_env(dirs))
    out = EvaluateStage(cfg).run(WorkerContext(tmp_path / "wd", {"policies": inputs}, 1))
    md = (out.path / "matrix.md").read_text()
    assert "| *policy* | *imported* | *trained here* |" in md
    assert ("lt_expert_tables scores 0 % on its own terrain tables at difficulty 0.15: it trained on tables over "
            "difficulties 0–0.5, and its training ended at 0 % success there.") in md
    assert "expert_climb scores" not in md  # climb is not its terrain: no note
