"""A stage kind is one unit: it declares its config, inputs and output on itself, imports no other kind, and a new
kind (a plugin) gets the same checks as the built-in ones without touching registry/."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest
import yaml

from orchestrator.errors import PipelineError
from orchestrator.loader import parse_pipeline
from stages.base import (STAGE_KINDS, StageConfig, config_class, declared_inputs, input_kind_error,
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
    kinds = {_kind_package(k) for k in STAGE_KINDS if STAGE_KINDS[k][1].startswith("stages.")}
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
        if not STAGE_KINDS[kind][1].startswith("stages."):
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
    return {k for k in STAGE_KINDS if STAGE_KINDS[k][1].startswith("stages.") and "env" in config_class(k).model_fields}


def test_a_profile_that_sets_the_env_sets_it_for_every_simulating_kind():
    assert _simulating_kinds() == {"expert", "distill", "finetune", "evaluate", "hierarchical", "vae"}
    for path in sorted((ROOT / "pipelines" / "profiles").glob("*.yaml")):
        defaults = yaml.safe_load(path.read_text())["defaults"]
        envs = {kind: d["env"] for kind, d in defaults.items() if "env" in d}
        if envs:
            assert set(envs) == _simulating_kinds(), f"{path.name}: env for {sorted(envs)} only"
            assert all(env == next(iter(envs.values())) for env in envs.values()), path.name
