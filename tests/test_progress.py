"""Progress of long work: a real training stage run through `parkour pipeline run` prints plain progress lines when
its output is not a terminal, and its final numbers stay; on a terminal the display draws a bar with an ETA."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import textwrap

import pytest

from orchestrator.display import Every, RichDisplay, format_duration, format_fields, parse_every

TINY_EXPERT = """\
name: progress
stages:
  expert:
    kind: expert
    config:
      terrains: {walk: 1.0}
      num_envs: 8
      iterations: 2
      eval_episodes: 0
      env: {num_rows: 1}
      ppo: {num_steps_per_env: 8, actor_hidden_dims: [16], critic_hidden_dims: [16], num_mini_batches: 1,
            num_learning_epochs: 1}
"""


def test_a_training_stage_off_a_terminal_prints_iteration_lines(tmp_path, store_home):
    path = tmp_path / "progress.yaml"
    path.write_text(TINY_EXPERT)
    env = {**os.environ, "PARKOUR_HOME": str(store_home), "COLUMNS": "80", "PARKOUR_PROGRESS_EVERY": "1"}
    env.pop("PARKOUR_TRACKING_URI", None)
    run = subprocess.run([sys.executable, "-m", "orchestrator.cli", "pipeline", "run", str(path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    progress = [ln for ln in lines if re.match(r"\s+progress expert  \d/2 \(\d+%\)", ln)]
    assert progress, run.stdout
    assert all("steps/s" in ln for ln in progress)
    assert "\x1b[" not in run.stdout and "\r" not in run.stdout  # a pipe gets plain lines, no terminal codes
    done = [ln for ln in lines if re.match(r"\s+done expert  expert@v1", ln)]
    assert len(done) == 1 and "(2/2 (100%)" in done[0] and "steps/s" in done[0], run.stdout


def test_a_bad_progress_interval_is_one_line(tmp_path, store_home):
    path = tmp_path / "progress.yaml"
    path.write_text(TINY_EXPERT)
    env = {**os.environ, "PARKOUR_HOME": str(store_home)}
    run = subprocess.run([sys.executable, "-m", "orchestrator.cli", "pipeline", "run", str(path),
                          "--progress-every", "soon"], capture_output=True, text=True, env=env, timeout=60)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.strip().splitlines() == ["error: --progress-every: progress interval 'soon': expected e.g. "
                                               "30s, 2m, 10% or 25 (steps)"]


def test_intervals_and_formats():
    assert parse_every("30s,10%") == Every(seconds=30.0, fraction=0.1)
    assert parse_every("2m") == Every(seconds=120.0) and parse_every("25") == Every(steps=25)
    for bad in ("", "0", "-5s", "1.5", "ten", "5h"):
        with pytest.raises(ValueError):
            parse_every(bad)
    assert format_duration(42) == "42s" and format_duration(200) == "3m20s" and format_duration(7500) == "2h05m"
    assert format_fields({"steps_per_s": 1234.0, "success": 0.123, "success_walk": float("nan")}) == \
        "1.23k steps/s, success 12%"
    assert format_fields({"episodes_per_s": 12.5, "loss": 0.25}) == "12.5 episodes/s, loss 0.25"


class Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def _feed(display: RichDisplay, clock: Clock, steps) -> None:
    display.event("expert", "running", "1 thread(s)")
    for t, step in steps:
        clock.now = 1000.0 + t
        display.progress("expert", step, 100, {"steps_per_s": 1000.0, "success": 0.5})


def test_plain_lines_follow_the_interval():
    from rich.console import Console

    out, clock = io.StringIO(), Clock()
    display = RichDisplay("10%", console=Console(file=out, width=80), clock=clock)
    assert not display.live
    _feed(display, clock, [(0, 1), (1, 5), (2, 10), (3, 12), (4, 19), (5, 21), (6, 100)])
    display.event("expert", "done", "expert@v1")
    display.close()
    steps = [int(m) for m in re.findall(r"progress expert  (\d+)/100", out.getvalue())]
    assert steps == [1, 10, 21, 100]  # the first report, then each 10 % crossed, and the end
    assert "21/100 (21%), 1k steps/s, success 50%, ETA 20s" in out.getvalue()  # 4 steps/s since the first report
    assert "done expert  expert@v1  (100/100 (100%), 1k steps/s, success 50%; 6s)" in out.getvalue()


def test_on_a_terminal_one_bar_per_stage_and_the_end_stays():
    from rich.console import Console

    out, clock = io.StringIO(), Clock()
    display = RichDisplay(console=Console(file=out, width=100, force_terminal=True), clock=clock)
    assert display.live
    _feed(display, clock, [(0, 10), (10, 20)])
    display._progress.refresh()
    text = out.getvalue()
    assert "20/100" in text and "1k steps/s, success 50%, ETA 1m20s" in text
    assert "progress expert" not in text  # no plain lines on a terminal
    display.event("expert", "done", "expert@v1")
    display.close()
    plain = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out.getvalue())
    assert "done expert  expert@v1  (20/100 (20%), 1k steps/s, success 50%; 10s)" in plain


def test_pipeline_status_shows_a_running_stage_progress(tmp_path, store_home):
    """A stage's progress file as `pipeline status` reads it (here left by a run stopped before its end)."""
    from orchestrator.context import write_json_atomic
    from orchestrator.plan import plan, workdir
    from orchestrator.loader import load_pipeline
    from registry import Registry
    from typer.testing import CliRunner

    from orchestrator.cli import app

    path = tmp_path / "progress.yaml"
    path.write_text(textwrap.dedent(TINY_EXPERT))
    key = plan(load_pipeline(path), Registry())[0].key
    wd = workdir(Registry(), key)
    wd.mkdir(parents=True)
    (wd / "checkpoint.pt").write_bytes(b"")
    write_json_atomic(wd / "progress.json", {"step": 1, "total": 2, "fields": {"steps_per_s": 640.0,
                                                                              "success": float("nan")}})
    result = CliRunner().invoke(app, ["pipeline", "status", str(path)], env={"PARKOUR_HOME": str(store_home),
                                                                              "COLUMNS": "80"})
    assert result.exit_code == 0 and "resumable" in result.stdout and "step 1/2, 640 steps/s" in result.stdout


def test_a_bad_progress_environment_warns_and_keeps_the_default(monkeypatch):
    from rich.console import Console

    monkeypatch.setenv("PARKOUR_PROGRESS_EVERY", "often")
    out = io.StringIO()
    display = RichDisplay(console=Console(file=out, width=200))
    display.close()
    assert display.every == parse_every("30s,10%")
    assert "warning - $PARKOUR_PROGRESS_EVERY: progress interval 'often'" in " ".join(out.getvalue().split())
