"""`include:` profiles: shared defaults merged under a pipeline's own; errors name the file and line of the value."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
import yaml

from orchestrator.errors import PipelineError
from orchestrator.loader import load_pipeline

ROOT = Path(__file__).resolve().parent.parent
LAPTOP = (ROOT / "pipelines" / "profiles" / "laptop.yaml").read_text()

ROBOT = """\
defaults:
  distill:
    env: {pd_stiffness: 150.0, pd_damping: 4.0, num_rows: 3}
  finetune:
    terrains: {walk: 0.5, climb: 0.5}
    env: {pd_stiffness: 150.0, pd_damping: 4.0}
"""

PIPELINE = """\
include: profiles/robot.yaml
defaults:
  distill:
    env: {num_rows: 5}
  finetune:
    terrains: {jump: 1.0}
stages:
  distill:
    kind: distill
    inputs: {experts: ["e@latest"]}
    config: {terrains: {walk: 1.0}}
  finetune:
    kind: finetune
    inputs: {start: "${distill}"}
"""


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))
    return path


def test_profile_defaults_go_under_the_pipelines_key_by_key(tmp_path):
    write(tmp_path / "profiles" / "robot.yaml", ROBOT)
    p = load_pipeline(write(tmp_path / "p.yaml", PIPELINE))
    env = p.stages["distill"].config.env_config({"walk": 1.0})
    assert (env.pd_stiffness, env.pd_damping, env.num_rows) == (150.0, 4.0, 5)  # num_rows: the pipeline's
    ft = p.stages["finetune"].config
    assert dict(ft.terrains) == {"jump": 1.0}  # a terrain mix replaces the profile's whole (REPLACED)
    assert ft.env_config().pd_stiffness == 150.0


def test_later_includes_and_nested_includes_override_earlier(tmp_path):
    write(tmp_path / "base.yaml", "defaults:\n  distill: {iterations: 7, num_envs: 16}\n")
    write(tmp_path / "mid.yaml", "include: base.yaml\ndefaults:\n  distill: {iterations: 9}\n")
    write(tmp_path / "top.yaml", "defaults:\n  distill: {num_envs: 32}\n")
    path = write(tmp_path / "p.yaml", """\
        include: [mid.yaml, top.yaml]
        stages:
          distill: {kind: distill, inputs: {experts: ["e@latest"]}, config: {terrains: {walk: 1.0}}}
        """)
    cfg = load_pipeline(path).stages["distill"].config
    assert (cfg.iterations, cfg.num_envs) == (9, 32)


def test_a_bad_value_in_a_profile_names_the_profiles_file_and_line(tmp_path):
    bad = ROBOT.replace("  distill:\n", "  distill:\n    iterations: lots\n")
    profile = write(tmp_path / "profiles" / "robot.yaml", bad)
    with pytest.raises(PipelineError) as err:
        load_pipeline(write(tmp_path / "p.yaml", PIPELINE))
    assert str(err.value).startswith(f"{profile}:3: defaults.distill.iterations: Input should be a valid integer")
    # the same field set in the pipeline itself is reported there
    text = PIPELINE.replace("  distill:\n    env", "  distill:\n    iterations: many\n    env")
    with pytest.raises(PipelineError) as err:
        load_pipeline(write(tmp_path / "q.yaml", text))
    assert str(err.value).startswith(f"{tmp_path / 'q.yaml'}:4: defaults.distill.iterations")


@pytest.mark.parametrize("case, message", [
    ("missing", "include: no profile file 'profiles/nope.yaml'"),
    ("cycle", "include cycle"),
    ("stages", "a profile holds `defaults:`, `robot:` (and `include:`) only"),
    ("type", "include: a profile file or a list of them"),
])
def test_bad_includes_are_one_line_errors(tmp_path, case, message):
    write(tmp_path / "profiles" / "robot.yaml", ROBOT)
    text = PIPELINE
    if case == "missing":
        text = PIPELINE.replace("profiles/robot.yaml", "profiles/nope.yaml")
    elif case == "cycle":
        write(tmp_path / "profiles" / "robot.yaml", "include: ../p.yaml\n" + ROBOT)
    elif case == "stages":
        write(tmp_path / "profiles" / "robot.yaml", ROBOT + "stages: {}\n")
    elif case == "type":
        text = PIPELINE.replace("include: profiles/robot.yaml", "include: {a: 1}")
    path = write(tmp_path / "p.yaml", text)
    with pytest.raises(PipelineError) as err:
        load_pipeline(path)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_demo_takes_the_committed_experts_robot_from_the_laptop_profile():
    """The profile names the robot variant once; every stage of the demo that simulates gets the fields it fixes."""
    from sim.variants import robot_variants
    from stages.settings import env_config, takes_env

    assert yaml.safe_load(LAPTOP) == {"robot": "anymal_d_laptop"}
    fixes = robot_variants()["anymal_d_laptop"].fixes
    p = load_pipeline(ROOT / "pipelines" / "demo.yaml")
    simulating = [s for s in p.order if takes_env(type(p.stages[s].config))]
    assert {"distill", "finetune", "evaluate"} <= set(simulating)
    for sid in simulating:
        env = p.stages[sid].config.env
        assert {k: env.given()[k] for k in fixes} == fixes, sid
        assert env_config(env).robot == "anymal_d_laptop", sid
    assert p.stages["finetune"].config.env.initial_max_row == 2  # the demo's own settings stay on top
    assert p.stages["finetune"].config.env.num_rows == 5


def test_the_students_fine_tuning_reward_is_one_profile():
    """The recipe is written once (profiles/finetune_reward.yaml); the pipelines that fine-tune with it include it."""
    recipe = yaml.safe_load((ROOT / "pipelines" / "profiles" / "finetune_reward.yaml").read_text())
    rewards = recipe["defaults"]["finetune"]["env"]["rewards"]
    writing_it = [p.relative_to(ROOT).as_posix() for p in sorted((ROOT / "pipelines").rglob("*.yaml"))
                  if "only_positive: true" in p.read_text()]
    assert writing_it == ["pipelines/profiles/finetune_reward.yaml"]
    for name, stage in (("demo.yaml", "finetune"), ("baselines.yaml", "finetune"), ("baselines.yaml", "hier_pre")):
        got = load_pipeline(ROOT / "pipelines" / name).stages[stage].config.env.rewards
        assert {k: getattr(got, k) for k in rewards if k != "weights"} == {
            k: (tuple(v) if isinstance(v, list) else v) for k, v in rewards.items() if k != "weights"}, (name, stage)
        assert {k: got.weights[k] for k in rewards["weights"]} == rewards["weights"], (name, stage)
