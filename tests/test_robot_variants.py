"""Named robot variants (sim/robots.yaml): a pipeline names one once, its stages get exactly the fields it fixes (the
same content keys as writing them out), a trained policy records it, and a stage refuses a policy of another."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from orchestrator.errors import PipelineError
from orchestrator.keys import content_key
from orchestrator.loader import load_pipeline
from sim.config import EnvConfig
from sim.variants import robot_variants, variant_of
from stages.settings import env_config

LAPTOP = "anymal_d_laptop"
FIELDS = "{pd_stiffness: 150.0, pd_damping: 4.0, joint_velocity_termination: false, termination_tilt_deg: 70.0}"

NAMED = """\
robot: anymal_d_laptop
stages:
  walk: {kind: expert, config: {terrains: {walk: 1.0}, env: {num_rows: 3}}}
  evaluate: {kind: evaluate, config: {terrains: [walk]}, inputs: {policies: ["${walk}"]}}
"""

EXPLICIT = f"""\
defaults:
  expert: {{env: {FIELDS}}}
  evaluate: {{env: {FIELDS}}}
stages:
  walk: {{kind: expert, config: {{terrains: {{walk: 1.0}}, env: {{num_rows: 3}}}}}}
  evaluate: {{kind: evaluate, config: {{terrains: [walk]}}, inputs: {{policies: ["${{walk}}"]}}}}
"""


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))
    return path


def test_a_named_variant_resolves_to_the_env_of_its_fields_written_out(tmp_path, monkeypatch):
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "fixed")
    named = load_pipeline(write(tmp_path / "named.yaml", NAMED))
    explicit = load_pipeline(write(tmp_path / "explicit.yaml", EXPLICIT))
    for sid in ("walk", "evaluate"):
        a, b = named.stages[sid], explicit.stages[sid]
        assert a.config.model_dump(mode="json") == b.config.model_dump(mode="json"), sid
        assert content_key(a.kind, a.config, {}) == content_key(b.kind, b.config, {}), sid
    env = env_config(named.stages["walk"].config.env, terrains={"walk": 1.0})
    assert env == env_config(explicit.stages["walk"].config.env, terrains={"walk": 1.0})
    assert env.robot == LAPTOP and (env.pd_stiffness, env.termination_tilt_deg, env.num_rows) == (150.0, 70.0, 3)
    assert EnvConfig(robot=LAPTOP) == EnvConfig(**robot_variants()[LAPTOP].fixes)  # the name is what the values are
    assert EnvConfig().robot == "anymal_d" and variant_of({"pd_stiffness": 150.0}) == "anymal_d"


def test_a_stage_may_name_its_own_variant_and_a_profile_may_name_the_pipelines(tmp_path):
    write(tmp_path / "profiles" / "robot.yaml", "robot: anymal_d_laptop\n")
    p = load_pipeline(write(tmp_path / "p.yaml", """\
        include: profiles/robot.yaml
        stages:
          walk: {kind: expert}
          base: {kind: expert, config: {env: {robot: anymal_d}}}
        """))
    assert p.stages["walk"].config.env.given()["pd_stiffness"] == 150.0
    assert p.stages["base"].config.env.given() == {}  # the base robot fixes nothing: EnvConfig's defaults


def test_a_variant_fixes_its_fields(tmp_path):
    path = write(tmp_path / "p.yaml", NAMED.replace("env: {num_rows: 3}", "env: {num_rows: 3, pd_stiffness: 80}"))
    with pytest.raises(PipelineError) as err:
        load_pipeline(path)
    msg = str(err.value)
    assert f"{path}:3: stages.walk.config.env.pd_stiffness: robot anymal_d_laptop fixes pd_stiffness at 150.0" in msg
    assert "\n" not in msg


@pytest.mark.parametrize("where, line, field", [
    ("pipeline", 1, "robot"),
    ("stage", 3, "stages.walk.config.env.robot"),
    ("profile", 1, "robot"),
])
def test_an_unknown_variant_is_a_one_line_load_error_naming_file_and_field(tmp_path, where, line, field):
    text, file = NAMED.replace("robot: anymal_d_laptop", "robot: anymal_x"), tmp_path / "p.yaml"
    if where == "stage":
        text = NAMED.replace("robot: anymal_d_laptop\n", "").replace("{num_rows: 3}", "{num_rows: 3, robot: nope}")
        text = "name: p\n" + text
    elif where == "profile":
        file = write(tmp_path / "profiles" / "robot.yaml", "robot: anymal_x\n")
        text = "include: profiles/robot.yaml\n" + NAMED.replace("robot: anymal_d_laptop\n", "")
    path = write(tmp_path / "p.yaml", text)
    with pytest.raises(PipelineError) as err:
        load_pipeline(path)
    msg = str(err.value)
    assert msg.startswith(f"{file}:{line}: {field}: ") and "unknown robot variant" in msg and "\n" not in msg
    assert "anymal_d_laptop" in msg  # the known ones


def test_a_variant_is_data_a_user_adds_without_code(tmp_path):
    good = write(tmp_path / "robots.yaml", "soft:\n  summary: softer joints\n  fixes: {pd_stiffness: 40.0}\n")
    assert robot_variants(good)["soft"].fixes == {"pd_stiffness": 40.0} and "anymal_d" in robot_variants(good)
    for text, message in (("bad: {fixes: {pd_stifness: 1.0}}\n", "fixes.pd_stifness: not an EnvConfig field"),
                          ("bad: {fixes: {pd_stiffness: -1}}\n", "greater than 0"),
                          ("bad: {fixes: {robot: anymal_d}}\n", "fixes.robot: not an EnvConfig field")):
        path = write(tmp_path / f"{len(text)}.yaml", text)
        with pytest.raises(ValueError, match=rf"{path}: robot variant 'bad': .*{message}"):
            robot_variants(path)


@pytest.fixture(scope="module")
def laptop_expert(tmp_path_factory) -> Path:
    """A one-iteration walk expert with tiny nets on the laptop robot."""
    from orchestrator.context import WorkerContext
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage

    cfg = ExpertConfig(terrains={"walk": 1.0}, num_envs=4, iterations=1, eval_episodes=0,
                       env={"num_rows": 1, "robot": LAPTOP},
                       ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16],
                            "num_mini_batches": 1, "num_learning_epochs": 1})
    return Path(ExpertStage(cfg).run(WorkerContext(tmp_path_factory.mktemp("laptop") / "expert", {}, 1)).path)


def test_a_policy_records_its_variant_and_a_stage_on_another_refuses_it(laptop_expert, tmp_path):
    from orchestrator.context import WorkerContext
    from stages.base import InputArtifact
    from stages.evaluate.config import EvaluateConfig
    from stages.evaluate.stage import EvaluateStage
    from stages.policy import read_policy

    assert read_policy(laptop_expert).info["actuation"]["robot"] == LAPTOP
    inp = InputArtifact("laptop_walk", 1, "expert", laptop_expert, ("walk",))
    same = EvaluateConfig(terrains=["walk"], episodes=2, num_envs=2, env={"robot": LAPTOP})
    assert EvaluateStage(same).run(WorkerContext(tmp_path / "same", {"policies": [inp]}, 1)).kind == "evaluation"
    # the gains alone would pass: the variant's other fields (its terminations) differ, and its name says so
    other = EvaluateConfig(terrains=["walk"], episodes=2, num_envs=2, env={"pd_stiffness": 150.0, "pd_damping": 4.0})
    with pytest.raises(ValueError) as err:
        EvaluateStage(other).run(WorkerContext(tmp_path / "other", {"policies": [inp]}, 1))
    msg = str(err.value)
    assert "laptop_walk@v1: trained on robot anymal_d_laptop, but this stage's env is robot anymal_d" in msg
    assert "\n" not in msg


def test_the_product_pipelines_name_the_robot_instead_of_writing_its_fields():
    root = Path(__file__).resolve().parent.parent / "pipelines"
    fixed = robot_variants()[LAPTOP].fixes
    writing = [p.name for p in sorted(root.rglob("*.yaml")) if any(f"{k}:" in p.read_text() for k in fixed)]
    assert writing == [] and "robot: anymal_d_laptop" in (root / "profiles" / "laptop.yaml").read_text()
