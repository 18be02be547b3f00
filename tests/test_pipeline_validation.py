"""Hostile pipelines: each is refused when it loads (or, for registry refs, before `run` does any work) with one line
naming file:line, a non-zero exit, and nothing written."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.engine import Engine
from orchestrator.errors import PipelineError
from orchestrator.loader import load_pipeline
from registry import Registry

ROOT = Path(__file__).resolve().parents[1]
EXPERT = str(ROOT / "checkpoints" / "lt_expert_walk")

# (what is wrong, the stages block, the line the error must name, words the message must hold)
HOSTILE = [
    ("input name typo", """\
       walk: {kind: expert, config: {iterations: 1}}
       climb: {kind: expert, config: {iterations: 1}, inputs: {init_frm: "${walk}"}}
     """, 3, "takes no input 'init_frm'"),
    ("fine-tuning from an evaluation", """\
       walk: {kind: import, config: {path: %s}}
       eval: {kind: evaluate, config: {terrains: [walk]}, inputs: {policies: ["${walk}"]}}
       tune:
         kind: finetune
         inputs: {start: "${eval}"}
     """ % EXPERT, 6, "takes foundation or finetuned artifacts; the output of stage 'eval' is an evaluation"),
    ("fine-tuning an expert", """\
       walk: {kind: import, config: {path: %s}}
       tune: {kind: finetune, inputs: {start: "${walk}"}}
     """ % EXPERT, 3, "is an expert"),
    ("distilling from a student", """\
       walk: {kind: import, config: {path: %s, kind: foundation}}
       student: {kind: distill, inputs: {experts: ["${walk}"]}}
     """ % EXPERT, 3, "takes expert artifacts"),
    ("negative terrain weight", """\
       walk:
         kind: expert
         config:
           terrains: {walk: 0.5, climb: -0.5}
     """, 5, "stages.walk.config.terrains.climb: terrain weight -0.5"),
    ("all-zero terrain weights", """\
       walk: {kind: expert, config: {terrains: {walk: 0, climb: 0.0}}}
     """, 2, "every terrain weight is 0"),
    ("NaN terrain weight", """\
       walk: {kind: expert, config: {terrains: {walk: .nan}}}
     """, 2, "terrain weight nan"),
    ("no terrains", """\
       walk: {kind: expert, config: {terrains: {}}}
     """, 2, "no terrains"),
    ("the same expert twice", """\
       walk: {kind: import, config: {path: %s}}
       student: {kind: distill, inputs: {experts: ["${walk}", "${walk}"]}}
     """ % EXPERT, 3, "names ${walk} twice"),
    ("a registry ref that is not a ref", """\
       tune: {kind: finetune, inputs: {start: "lt_finetune"}}
     """, 2, "bad input 'lt_finetune'"),
]


@pytest.mark.parametrize("what,stages,line,words", HOSTILE, ids=[h[0] for h in HOSTILE])
def test_hostile_pipeline_is_refused_with_file_and_line(tmp_path, parkour_home, what, stages, line, words):
    path = tmp_path / "bad.yaml"
    path.write_text("stages:\n" + textwrap.indent(textwrap.dedent(stages), "  "))
    with pytest.raises(PipelineError) as err:
        load_pipeline(path)
    message = str(err.value)
    assert message.startswith(f"{path}:{line}:") and words in message and "\n" not in message
    result = CliRunner().invoke(app, ["pipeline", "run", str(path)], env={"PARKOUR_HOME": str(parkour_home)})
    assert result.exit_code == 2 and result.output.count("\n") == 1 and f"{path}:{line}:" in result.output
    assert not parkour_home.exists()  # nothing written


def test_registry_refs_missing_or_of_the_wrong_kind_stop_run_before_any_work(tmp_path, store_home, monkeypatch):
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")
    made = tmp_path / "made.yaml"
    made.write_text('stages:\n  x_expert: {kind: t_expert}\n  x_eval: {kind: t_eval, inputs: {policies: '
                    '["${x_expert}"]}}\n')
    assert Engine(load_pipeline(made), Registry()).run().ok
    before = sorted(p.relative_to(store_home) for p in store_home.rglob("*") if "locks" not in p.parts)

    for ref, line, words in (("nobody@v1", 5, "no artifact nobody@v1"),
                             ("x_eval@v1", 5, "x_eval@v1 is an evaluation")):
        path = tmp_path / "uses.yaml"
        path.write_text(f'stages:\n  first: {{kind: t_expert, config: {{steps: 50}}}}\n  tune:\n'
                        f'    kind: finetune\n    inputs: {{start: "{ref}"}}\n')
        result = CliRunner().invoke(app, ["pipeline", "run", str(path)],
                                    env={"PARKOUR_HOME": str(store_home), "PARKOUR_PLUGINS": "test_pipeline_kinds"})
        assert result.exit_code == 2, result.output
        assert f"{path}:{line}: stages.tune.inputs.start:" in result.output and words in result.output
        after = sorted(p.relative_to(store_home) for p in store_home.rglob("*") if "locks" not in p.parts)
        assert after == before  # `first` did not run: nothing trained, registered or left in work/


def _laughs(levels: int = 9) -> str:
    """The "billion laughs": each anchor a list of nine aliases to the one before, 9^levels strings in ~600 bytes."""
    rows = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    rows += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, levels + 1)]
    return "\n".join(rows) + "\nstages:\n  walk: {kind: expert}\n"


# (what is wrong, the file's bytes, words the one-line error must hold)
UNREADABLE = [
    ("random bytes", bytes(range(128, 256)) * 3, "not a UTF-8 text file"),
    ("an alias bomb", _laughs().encode(), "aliases expand to more than"),
    ("a recursive alias", b"stages: &s {walk: {kind: expert, config: {x: *s}}}\n", "recursive YAML alias"),
    ("nesting too deep", b"stages: " + b"[" * 5000 + b"]" * 5000 + b"\n", "nested too deeply"),
    ("block nesting too deep", "stages:\n" + "".join(f"{' ' * i}k{i}:\n" for i in range(1, 500)), "nested too deeply"),
    ("an integer of 5000 digits", b"stages: {walk: {kind: expert, config: {num_envs: " + b"9" * 5000 + b"}}}\n",
     "YAML value error"),
    ("a file of 2 MB", b"# " + b"x" * (2 << 20) + b"\nstages: {}\n", "a pipeline file is at most"),
]


def test_a_device_is_read_no_further_than_the_bound():
    import time

    start = time.perf_counter()
    with pytest.raises(PipelineError, match="a pipeline file is at most"):
        load_pipeline("/dev/zero")  # endless: read whole, it would fill the memory
    assert time.perf_counter() - start < 1.0


@pytest.mark.parametrize("what,content,words", UNREADABLE, ids=[u[0] for u in UNREADABLE])
def test_a_file_that_is_no_pipeline_is_one_line_within_a_second(tmp_path, parkour_home, what, content, words):
    import time

    path = tmp_path / "bad.yaml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    start = time.perf_counter()
    with pytest.raises(PipelineError, match=words):
        load_pipeline(path)
    assert time.perf_counter() - start < 1.0  # the bomb expanded took minutes; the CLI's imports are not timed here
    result = CliRunner().invoke(app, ["pipeline", "plan", str(path)], env={"PARKOUR_HOME": str(parkour_home)})
    assert result.exit_code == 2 and result.output.count("\n") == 1, result.output
    assert result.output.startswith(f"error: {path}") and words in result.output and "Traceback" not in result.output
    assert not parkour_home.exists()


# (kind, the field, a value three zeros past its bound)
TOO_LARGE = [("expert", "num_envs", 100_000_000_000), ("expert", "iterations", 10 ** 9),
             ("expert", "eval_episodes", 10 ** 8), ("distill", "num_envs", 10 ** 8), ("finetune", "iterations", 10 ** 9),
             ("evaluate", "episodes", 10 ** 8), ("evaluate", "max_envs", 10 ** 8)]


@pytest.mark.parametrize("kind,name,value", TOO_LARGE, ids=[f"{k}.{n}" for k, n, _ in TOO_LARGE])
def test_sizes_past_their_bound_are_refused_and_the_bound_says_why(tmp_path, parkour_home, kind, name, value):
    from stages.base import config_class

    path = tmp_path / "big.yaml"
    path.write_text(f"stages:\n  big:\n    kind: {kind}\n    config:\n      {name}: {value}\n"
                    + ("      terrains: [walk]\n" if kind == "evaluate" else ""))
    with pytest.raises(PipelineError) as err:
        load_pipeline(path)
    assert str(err.value).startswith(f"{path}:5: stages.big.config.{name}: Input should be less than or equal to")
    assert "at most" in config_class(kind).model_fields[name].description  # the reason sits in the field's description


@pytest.mark.parametrize("name,value", [("num_rows", 100_000), ("num_cols", 5000)])
def test_a_world_grid_past_its_bound_is_refused(tmp_path, parkour_home, name, value):
    path = tmp_path / "grid.yaml"
    path.write_text(f"stages:\n  big:\n    kind: expert\n    config:\n      env:\n        {name}: {value}\n")
    with pytest.raises(PipelineError) as err:
        load_pipeline(path)
    assert str(err.value).startswith(f"{path}:6: stages.big.config.env.{name}: Input should be less than or equal to")


def test_an_included_profile_that_is_no_yaml_names_the_profile(tmp_path, parkour_home):
    profile = tmp_path / "profiles" / "bad.yaml"
    profile.parent.mkdir()
    profile.write_text(_laughs())
    path = tmp_path / "uses.yaml"
    path.write_text("include: profiles/bad.yaml\nstages:\n  walk: {kind: expert}\n")
    with pytest.raises(PipelineError, match="aliases expand to more than") as err:
        load_pipeline(path)
    assert str(err.value).startswith(f"{profile.resolve()}: ")  # the profile's file, not the pipeline's


def test_evaluation_tiles_past_the_worlds_grid_are_refused_as_tiles(tmp_path, parkour_home):
    path = tmp_path / "tiles.yaml"
    path.write_text("stages:\n  ev:\n    kind: evaluate\n    config:\n      terrains: [walk]\n      tiles: 20000\n")
    with pytest.raises(PipelineError, match=r":6: stages\.ev\.config\.tiles: Input should be less than or equal to"):
        load_pipeline(path)
