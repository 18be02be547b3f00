"""Per-kind code versions: a stage kind's content key covers the project modules it reaches, not every file."""

from __future__ import annotations

import sys
import textwrap

from orchestrator.codehash import closure_hash, module_closure
from orchestrator.keys import CODE_PACKAGES


def test_the_expert_depends_on_the_simulation_not_on_evaluation_or_distillation():
    expert = module_closure(("stages.expert.stage", "stages.expert.config"), CODE_PACKAGES)
    assert {"sim.env", "sim.rewards", "terrains.walk", "stages.training", "stages.rollout"} <= set(expert)
    assert "stages.models" in expert  # named by a "module:Class" string in rl_config (rsl_rl builds it)
    assert not {"stages.evaluate.runner", "stages.distill.stage", "stages.finetune.stage", "stages.imported"} & \
        set(expert)
    evaluate = module_closure(("stages.evaluate.stage",), CODE_PACKAGES)
    assert "stages.evaluate.runner" in evaluate


def test_the_hash_follows_function_level_and_string_imports_only(tmp_path, monkeypatch):
    pkg = tmp_path / "hashpkg"
    pkg.mkdir()
    files = {
        "__init__.py": "",
        "entry.py": """\
            from . import helper
            CLASS = "hashpkg.named:Thing"

            def run():
                from hashpkg.lazy import go
                return go()
            """,
        "helper.py": "X = 1\n",
        "lazy.py": "def go():\n    return 1\n",
        "named.py": "class Thing: ...\n",
        "unrelated.py": "Y = 2\n",
        "robot.xml": "<mujoco/>\n",
    }
    for name, text in files.items():
        (pkg / name).write_text(textwrap.dedent(text))
    monkeypatch.syspath_prepend(str(tmp_path))
    found = module_closure(("hashpkg.entry",), ("hashpkg",))
    assert sorted(found) == ["hashpkg", "hashpkg.entry", "hashpkg.helper", "hashpkg.lazy", "hashpkg.named"]
    assert "hashpkg" not in sys.modules  # found by path: nothing was imported

    before = closure_hash(("hashpkg.entry",), ("hashpkg",))
    (pkg / "unrelated.py").write_text("Y = 3\n")
    assert closure_hash(("hashpkg.entry",), ("hashpkg",)) == before
    for name, text in (("lazy.py", "def go():\n    return 2\n"), ("named.py", "class Thing:\n    pass\n"),
                       ("robot.xml", "<mujoco model='x'/>\n")):
        (pkg / name).write_text(text)
        after = closure_hash(("hashpkg.entry",), ("hashpkg",))
        assert after != before, name
        before = after


def test_a_config_field_left_at_its_default_does_not_change_the_content_key():
    from orchestrator.keys import content_key
    from sim.layout import EXPERT_OBS
    from stages.expert.config import ExpertConfig

    key = content_key("expert", ExpertConfig(iterations=5), {})
    # a field added later with a default (here: set to it explicitly) keeps the keys of existing stores
    assert content_key("expert", ExpertConfig(iterations=5, actor_obs=EXPERT_OBS), {}) == key
    assert content_key("expert", ExpertConfig(iterations=6), {}) != key
    assert content_key("expert", ExpertConfig(iterations=5, actor_obs=EXPERT_OBS + ("scan",)), {}) != key
