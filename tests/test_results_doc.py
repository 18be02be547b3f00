"""`make results`: the committed checkpoints' matrix written into the results page between its markers."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from stages.evaluate.results import END, START, load_spec, write_between_markers

CHECKPOINTS = Path(__file__).resolve().parents[1] / "checkpoints"


def test_the_generated_part_is_replaced_and_the_rest_kept(tmp_path):
    page = tmp_path / "results.md"
    page.write_text(f"# Results\n\nintro\n\n## Current matrix\n\n{START}\n\n## History\n\nold notes\n")
    write_between_markers(page, f"{START}\nfirst\n{END}")
    once = page.read_text()
    assert once == f"# Results\n\nintro\n\n## Current matrix\n\n{START}\nfirst\n{END}\n\n## History\n\nold notes\n"
    write_between_markers(page, f"{START}\nsecond\n{END}")
    assert page.read_text() == once.replace("first", "second")  # idempotent: one matrix, never two
    bare = tmp_path / "bare.md"
    bare.write_text("# Results\n")
    write_between_markers(bare, f"{START}\nx\n{END}")
    assert bare.read_text() == f"# Results\n\n## Current matrix\n\n{START}\nx\n{END}\n"


def test_the_committed_spec_names_committed_checkpoints():
    spec = load_spec(CHECKPOINTS / "matrix.yaml")
    assert set(spec.groups.values()) == {"expert", "foundation", "fine-tuned"}
    assert all((d / "policy.pt").is_file() for d in spec.dirs)


def test_the_results_page_marks_both_ends_of_its_generated_matrix():
    """Without the end marker `make results` would take the prose under the matrix for its own."""
    page = (CHECKPOINTS.parent / "docs" / "results.md").read_text()
    assert page.count(START) == 1 and page.count(END) == 1 and page.index(START) < page.index(END)


def test_a_bad_spec_is_one_line_naming_file_and_field(tmp_path):
    bad = tmp_path / "matrix.yaml"
    bad.write_text(yaml.safe_dump({"policies": {"expert": ["nope"]}, "terrains": ["walk"], "episodes": 4}))
    with pytest.raises(ValueError, match=r"matrix.yaml: policies.expert: nope is not a checkpoint"):
        load_spec(bad)
    bad.write_text(yaml.safe_dump({"policies": {"expert": ["x"]}, "terrains": [], "episodes": 4}))
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "policy.pt").write_bytes(b"")
    with pytest.raises(ValueError, match=r"matrix.yaml: terrains"):
        load_spec(bad)


def test_make_results_writes_the_matrix_with_intervals_command_and_machine(tmp_path, parkour_home):
    from orchestrator.cli import app

    shutil.copytree(CHECKPOINTS / "lt_expert_walk_tuned", tmp_path / "lt_expert_walk_tuned")
    spec = tmp_path / "matrix.yaml"
    spec.write_text(yaml.safe_dump({"policies": {"expert": ["lt_expert_walk_tuned"]}, "terrains": ["walk", "climb"],
                                    "episodes": 3, "difficulty": 0.3, "terrain_difficulty": {"climb": 0.1}}))
    page = tmp_path / "results.md"
    page.write_text(f"# Results\n\n## Current matrix\n\n{START}\n\n## History\n")
    res = CliRunner().invoke(app, ["results", "--spec", str(spec), "--into", str(page), "--threads", "1"])
    assert res.exit_code == 0, res.output
    text = page.read_text()
    assert text.count(START) == 1 and text.count(END) == 1 and text.endswith("\n## History\n")
    assert "**3 roll-outs a cell** (the paper: 1000)" in text and "difficulty 0.3 (except `climb` 0.1)" in text
    assert "Measured by `make results` on " in text and " cores of an " in text
    assert "| *policy* | *expert* |" in text
    row = next(line for line in text.splitlines() if line.startswith("| `walk` |"))
    assert "(" in row and "–" in row  # the rate with its interval
    assert "results: 1/2 cells" in res.stderr or "results: 2/2 cells" in res.stderr
