"""A stage kind is one unit: it declares its config, inputs and output on itself, imports no other kind, and a new
kind (a plugin) gets the same checks as the built-in ones without touching registry/."""

from __future__ import annotations

import ast
import pickle
import re
import sys
from pathlib import Path

import pytest
import yaml

from orchestrator.errors import PipelineError
from orchestrator.loader import parse_pipeline
from stages.base import (BUILT_IN_KINDS, STAGE_KINDS, StageConfig, config_class, declared_inputs, input_kind_error,
                         register_stage_kind)

ROOT = Path(__file__).resolve().parent.parent


def _kind_package(kind: str) -> str:
    """The module a kind lives in: its package `stages/<kind>/`, or its one module (`stages.imported`)."""
    module = STAGE_KINDS[kind][1].partition(":")[0]
    parts = module.split(".")
    return ".".join(parts[:2]) if (ROOT / parts[0] / parts[1]).is_dir() else module


def _imports(path: Path) -> list[tuple[int, str]]:
    """Every module a file imports, at any depth (function-level imports too)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out += [(node.lineno, node.module)] + [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
    return out


def test_no_kind_imports_another_kind_and_nothing_else_in_stages_imports_a_kind():
    kinds = {_kind_package(k) for k in BUILT_IN_KINDS}
    assert {"stages.expert", "stages.distill", "stages.evaluate", "stages.vae", "stages.imported"} <= kinds
    found = []
    for path in sorted((ROOT / "stages").rglob("*.py")):
        rel = path.relative_to(ROOT)
        own = ".".join(rel.with_suffix("").parts)
        for line, module in _imports(path):
            reached = next((k for k in kinds if module == k or module.startswith(k + ".")), None)
            if reached and not (own == reached or own.startswith(reached + ".")):
                found.append(f"{rel}:{line} imports {module}")
    # shared helpers live in shared modules (stages/experts.py, stages/skills/, stages/policy.py, ...)
    assert not found, "\n".join(found)


def test_the_checker_sees_a_kind_importing_a_kind(tmp_path):
    bad = tmp_path / "stage.py"
    bad.write_text("def run():\n    from stages.distill.stage import read_experts\n")
    assert (2, "stages.distill.stage") in _imports(bad)


def test_every_built_in_kind_declares_its_output_and_what_each_input_accepts():
    for kind in STAGE_KINDS:
        if kind not in BUILT_IN_KINDS:
            continue  # a test's or a plugin's kind
        cls = config_class(kind)
        inputs = declared_inputs(cls)
        assert inputs is not None, kind
        assert all(spec.accepts for spec in inputs.values()), kind  # none silently takes any artifact
        assert kind == "import" or cls.OUTPUT, kind
    assert config_class("vae").OUTPUT == "vae" and config_class("hierarchical").OUTPUT == "hierarchical"


def test_a_bad_declaration_fails_when_the_kind_is_defined():
    from stages.base import Input

    with pytest.raises(TypeError, match="unknown artifact kinds"):
        Input("one", ("expertt",))
    with pytest.raises(TypeError, match="arity"):
        Input("two")
    with pytest.raises(TypeError, match="OUTPUT: unknown artifact kind"):
        type("BadConfig", (StageConfig,), {"OUTPUT": "policy", "__module__": __name__})


@pytest.fixture
def kinds():
    """STAGE_KINDS as it was after the test (plugins register themselves into it)."""
    saved = dict(STAGE_KINDS)
    yield
    STAGE_KINDS.clear()
    STAGE_KINDS.update(saved)


def test_a_plugin_kind_gets_input_checks_without_the_registry(tmp_path, monkeypatch, kinds):
    """The stage-kind section of docs/extending.md, as written, registered as a plugin module."""
    page = (ROOT / "docs" / "extending.md").read_text()
    body = page.split("\n## A stage kind\n", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", body, re.S).group(1)
    (tmp_path / "policy_size.py").write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PARKOUR_PLUGINS", "policy_size")
    monkeypatch.delitem(sys.modules, "policy_size", raising=False)
    walk = str(ROOT / "checkpoints" / "lt_expert_walk")
    pipeline = f"""
stages:
  walk: {{kind: import, config: {{path: {walk}}}}}
  evaluate: {{kind: evaluate, inputs: {{policies: ["${{walk}}"]}}, config: {{terrains: [walk], episodes: 4}}}}
  size: {{kind: policy_size, inputs: {{policy: "${{walk}}"}}}}
  size_of_a_table: {{kind: policy_size, inputs: {{policy: "${{evaluate}}"}}}}
"""
    with pytest.raises(PipelineError) as err:
        parse_pipeline(pipeline, "size.yaml")
    assert "size.yaml:6" in str(err.value) and "stages.size_of_a_table.inputs.policy" in str(err.value)
    assert "input 'policy' of a policy_size stage takes" in str(err.value) and "is an evaluation" in str(err.value)
    loaded = parse_pipeline(pipeline.rsplit("\n  size_of_a_table", 1)[0] + "\n", "size.yaml")
    assert loaded.stages["size"].config.output_kind() == "evaluation"
    # the engine's check of a registry ref reads the same declaration
    assert input_kind_error("policy_size", "policy", "x@v1", "evaluation")
    assert not input_kind_error("policy_size", "policy", "x@v1", "foundation")


class AnyConfig(StageConfig):
    INPUTS = {"policy": "one"}  # a bare arity: any artifact kind


def test_a_kind_without_declared_artifact_kinds_takes_any(kinds):
    register_stage_kind("t_any", "stages.imported:ImportStage", AnyConfig)
    assert declared_inputs(AnyConfig)["policy"].arity == "one"
    assert input_kind_error("t_any", "policy", "x@v1", "evaluation") == ""


def _simulating_kinds() -> set[str]:
    from stages.settings import takes_env

    return {k for k in BUILT_IN_KINDS if takes_env(config_class(k))}


def test_a_profile_that_sets_the_physics_sets_it_for_every_simulating_kind():
    """The robot and its physics (gains, terminations, backend, ...) are the same for every kind that simulates: a
    policy is trained, distilled and evaluated on one (a profile's `robot:` reaches all of them). Rewards are a
    training recipe, set per kind."""
    assert _simulating_kinds() >= {"expert", "distill", "finetune", "evaluate", "hierarchical", "vae"}
    for path in sorted((ROOT / "pipelines" / "profiles").glob("*.yaml")):
        defaults = yaml.safe_load(path.read_text()).get("defaults") or {}
        envs = {kind: {k: v for k, v in d["env"].items() if k != "rewards"} for kind, d in defaults.items()
                if d.get("env")}
        physics = {k: v for env in envs.values() for k, v in env.items()}
        for kind in _simulating_kinds() if physics else ():
            assert envs.get(kind) == physics, f"{path.name}: {kind} runs on other physics"


def test_a_stage_schema_shows_the_env_fields():
    for kind in _simulating_kinds():
        schema = config_class(kind).model_json_schema()
        env = schema["$defs"][schema["properties"]["env"]["$ref"].rsplit("/", 1)[1]]["properties"]
        assert {k: v for k, v in env["backend"].items() if k != "description"} == {
            "default": "batch", "enum": ["batch", "warp"], "title": "Backend", "type": "string"}
        assert all(field.get("description") for field in env.values()), kind  # each env field says what it is for
        assert env["pd_stiffness"]["exclusiveMinimum"] == 0 and "leg_capsules" in env and "depth_noise" in env, kind
        assert not {"num_envs", "terrains", "obs_groups", "seed"} & set(env), kind
    evaluate = config_class("evaluate").model_json_schema()
    assert not {"num_rows", "curriculum", "rewards"} & set(evaluate["$defs"]["EvaluateEnvOverrides"]["properties"])


ENV_ERRORS = [
    ("pd_stiffness: -1", "env.pd_stiffness: Input should be greater than 0"),
    ("difficulty_range: [0.6, 0.2]", "env.difficulty_range: Value error, difficulty_range must satisfy"),
    ("pd_stifness: 100", "env.pd_stifness: Extra inputs are not permitted"),
    ("num_envs: 8", "env.num_envs: set by the stage; set it at the stage's top level instead"),
    ("backend: mujoco", "env.backend: Input should be 'batch' or 'warp'"),
    ("depth_noise: {blur_ksize: 4}", "env.depth_noise: Value error, blur_ksize must be odd"),
]


@pytest.mark.parametrize("line,message", ENV_ERRORS, ids=[e[0] for e in ENV_ERRORS])
def test_a_bad_env_field_is_named_with_its_line(line, message):
    text = f"stages:\n  walk:\n    kind: expert\n    config:\n      iterations: 3\n      env:\n        num_rows: 2\n" \
           f"        {line}\n"
    with pytest.raises(PipelineError) as err:
        parse_pipeline(text, "bad.yaml")
    assert str(err.value).startswith("bad.yaml:8: stages.walk.config.") and message in str(err.value), str(err.value)


def test_an_evaluation_refuses_the_env_fields_it_fixes():
    walk = ROOT / "checkpoints" / "lt_expert_walk"
    text = (f"stages:\n  walk: {{kind: import, config: {{path: {walk}}}}}\n  evaluate:\n    kind: evaluate\n"
            f"    inputs: {{policies: [\"${{walk}}\"]}}\n    config:\n      terrains: [walk]\n      env:\n"
            f"        curriculum: true\n")
    with pytest.raises(PipelineError, match=r"^e.yaml:9: stages.evaluate.config.env.curriculum: fixed by the "):
        parse_pipeline(text, "e.yaml")


def test_the_env_is_typed_and_keeps_what_the_pipeline_wrote():
    from orchestrator.keys import content_key
    from stages.expert.config import ExpertConfig

    written = {"pd_stiffness": 150, "rewards": {"weights": {"termination": 0}}, "difficulty_ranges": {"jump": [0, 0.2]}}
    cfg = ExpertConfig(env=written, iterations=3)
    assert cfg.env.pd_stiffness == 150.0 and isinstance(cfg.env.pd_stiffness, float)  # typed where read
    assert cfg.env.backend == "batch" and cfg.env.termination_tilt_deg == 135.0  # EnvConfig's defaults
    assert cfg.env.rewards.weights["termination"] == 0.0 and cfg.env.rewards.weights["track_position"] == 10.0
    # the config (its config.json, its content key) holds the env as written: 150 stays an int, the rewards partial
    dumped = cfg.model_dump(mode="json", exclude_defaults=True)
    assert dumped == {"iterations": 3, "env": written}
    assert ExpertConfig(iterations=3).model_dump(mode="json", exclude_defaults=True) == {"iterations": 3}
    assert ExpertConfig.model_validate(cfg.model_dump(mode="json")) == cfg
    assert content_key("expert", cfg, {}) != content_key("expert", ExpertConfig(env={**written, "pd_stiffness": 151},
                                                                                iterations=3), {})
    env = cfg.env_config()
    assert (env.pd_stiffness, env.num_envs, env.difficulty_ranges) == (150.0, 256, {"jump": (0.0, 0.2)})
    more = cfg.env.with_values(nthread=1)
    assert more.given() == {**written, "nthread": 1} and cfg.env.given() == written
    for config in (cfg, config_class("evaluate")(terrains=["walk"], env={"nthread": 1})):  # to worker processes
        back = pickle.loads(pickle.dumps(config))
        assert back == config and back.env.given() == config.env.given()



class DeclaredExpertConfig(StageConfig):
    OUTPUT = "expert"


class WrongKindStage:
    """Declares an expert, registers a foundation."""

    kind = "t_wrong"
    Config = DeclaredExpertConfig

    def __init__(self, config):
        self.config = config

    def run(self, ctx):
        from stages.base import StageOutput

        return StageOutput(kind="foundation", path=ctx.output_dir)


def test_a_run_whose_output_is_not_the_declared_kind_fails(tmp_path):
    from orchestrator.worker import StageTask, run_task

    task = StageTask(stage_id="wrong", kind="t_wrong", stage_path=f"{__name__}:WrongKindStage",
                     config=DeclaredExpertConfig(), inputs={}, workdir=str(tmp_path / "wd"))
    result = run_task(task)
    assert not result.ok and "returned a foundation artifact; its config declares expert" in result.error
