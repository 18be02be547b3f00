"""docs/config.md is generated from the stage kinds' pydantic models and kept current: a field added, removed or
redescribed in a config fails here until `parkour config-docs --out docs/config.md` is run."""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import BaseModel, Field
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.config_docs import COMMAND, OUT, _nested, product_kinds, render


def test_docs_config_md_is_current():
    assert OUT.is_file(), f"no {OUT}: run `{COMMAND}`"
    assert OUT.read_text() == render(), f"{OUT} is out of date: run `{COMMAND}`"


def test_every_kind_field_and_nested_model_has_its_row():
    text = render()
    kinds = product_kinds()
    assert {"expert", "distill", "finetune", "evaluate", "import"} <= set(kinds)
    for kind, cls in kinds.items():
        section = text.split(f"\n## {kind}\n", 1)[1].split("\n## ", 1)[0]
        assert all(f"| `{name}` |" in section for name in cls.model_fields), kind
    for model in _nested(list(kinds.values())):
        assert f"\n### {model.__name__}" in text and f"`{model.__name__}` (" in text


class _Inner(BaseModel):
    """Settings of the inner thing."""

    rate: float = Field(0.5, gt=0, description="how | fast")


class _Probe(BaseModel):
    """A config no kind has."""

    INPUTS: ClassVar[dict] = {"start": "one"}

    count: Annotated[int, Field(ge=1, le=9)] = 3
    mode: Literal["a", "b"] = "a"
    inner: _Inner = _Inner(rate=2.0)
    inners: dict[str, _Inner] | None = None
    names: tuple[str, ...] = Field(min_length=1, description="at least one")


def test_the_generator_names_no_field_it_reads_them_from_the_models():
    text = render({"probe": _Probe})
    assert "Inputs: `start` (one)." in text and "`_Probe` (test_config_docs.py): A config no kind has." in text
    assert "| `count` | int (≥ 1, ≤ 9) | `3` |  |" in text
    assert '| `mode` | "a" \\| "b" | `"a"` |  |' in text
    assert "| `inner` | [_Inner](#_inner) | [_Inner](#_inner) defaults, except `rate: 2.0` |  |" in text
    assert "| `inners` | dict[str, [_Inner](#_inner)] \\| None | `null` |  |" in text
    assert "| `names` | tuple[str, ...] (length ≥ 1) | required | at least one |" in text
    assert text.count("\n### _Inner\n") == 1 and "| `rate` | float (> 0) | `0.5` | how \\| fast |" in text


def test_the_command_writes_the_reference_and_checks_it(tmp_path):
    out = tmp_path / "config.md"
    stale = CliRunner().invoke(app, ["config-docs", "--out", str(out), "--check"])
    assert stale.exit_code == 1 and "out of date" in stale.output
    written = CliRunner().invoke(app, ["config-docs", "--out", str(out)])
    assert written.exit_code == 0 and out.read_text() == render()
    assert CliRunner().invoke(app, ["config-docs", "--out", str(out), "--check"]).exit_code == 0


def test_a_kind_a_test_or_plugin_registers_is_not_in_the_reference(monkeypatch):
    from stages.base import STAGE_KINDS

    before = render()
    monkeypatch.setitem(STAGE_KINDS, "t_docs", ("test_config_docs:Nothing", "stages.base:StageConfig"))
    assert "t_docs" not in product_kinds() and render() == before


def test_every_env_field_says_what_it_is_for():
    """EnvConfig and the settings it holds describe each field (docs/config.md's env tables have no empty cell)."""
    from sim.config import EnvConfig

    for model in [EnvConfig, *_nested([EnvConfig])]:
        assert not [n for n, f in model.model_fields.items() if not f.description], model.__name__
