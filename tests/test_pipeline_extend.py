"""`parkour add-terrain NAME --mesh FILE --pipeline P`: the terrain joins the catalogue and P gains one repeated
fine-tuning stage (plus its evaluation) after its last fine-tune, with comments and every other key unchanged."""

from __future__ import annotations

import textwrap
from typing import ClassVar

import pytest
import test_pipeline_kinds  # noqa: F401 — registers the t_* stage kinds
from pydantic import Field
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.extend import mix_terrains
from orchestrator.loader import load_pipeline
from orchestrator.plan import plan
from registry import Registry
from stages.base import STAGE_KINDS, StageConfig

catalogue = pytest.importorskip("terrains.catalogue")
trimesh = pytest.importorskip("trimesh")


class FinetuneTestConfig(StageConfig):
    INPUTS: ClassVar[dict[str, str] | None] = {"start": "one"}
    terrains: dict[str, float]
    iterations: int = Field(1, ge=1)


class EvaluateTestConfig(StageConfig):
    INPUTS: ClassVar[dict[str, str] | None] = {"policies": "many"}
    terrains: list[str]
    episodes: int = 10


PIPELINE = """\
# my experiment: keep this comment
stages:
  expert_walk: {kind: t_expert, config: {value: 1}}
  expert_climb: {kind: t_expert, config: {value: 2}}
  distill: {kind: t_distill, inputs: {experts: ["${expert_walk}", "${expert_climb}"]}}
  finetune:  # the first fine-tune
    kind: finetune
    inputs: {start: "${distill}"}
    config:
      terrains: {walk: 0.25, climb: 0.25, parkour_line: 0.5}
      iterations: 7
  evaluate:
    kind: evaluate
    inputs: {policies: ["${distill}", "${finetune}"]}
    config: {terrains: [walk, climb, parkour_line], episodes: 5}
executor: local
"""


@pytest.fixture
def test_kinds(monkeypatch):
    monkeypatch.setitem(STAGE_KINDS, "finetune", ("test_pipeline_kinds:TuneStage", f"{__name__}:FinetuneTestConfig"))
    monkeypatch.setitem(STAGE_KINDS, "evaluate", ("test_pipeline_kinds:ScoreStage", f"{__name__}:EvaluateTestConfig"))


def rubble_ply(path):
    ground = trimesh.creation.box(extents=(6.0, 6.0, 0.1))
    rocks = [trimesh.creation.box(extents=(0.6, 0.8, 0.3), transform=trimesh.transformations.translation_matrix(
        (x, y, 0.2))) for x, y in ((-1.0, 0.5), (0.5, -1.0), (1.5, 1.2))]
    trimesh.util.concatenate([ground, *rocks]).export(path)
    return path


def test_mix_keeps_proportions_and_gives_the_new_terrain_its_fraction():
    assert mix_terrains({"walk": 1.0, "climb": 3.0}, "stones", 0.2) == {"walk": 0.2, "climb": 0.6, "stones": 0.2}
    assert mix_terrains({"walk": 1.0}, "stones", 1.0) == {"stones": 1.0}  # the new terrain alone
    with pytest.raises(ValueError):
        mix_terrains({"walk": 1.0}, "stones", 0.0)


def test_add_terrain_from_a_mesh_extends_the_pipeline(tmp_path, parkour_home, test_kinds, monkeypatch):
    monkeypatch.setenv("PARKOUR_CODE_VERSION", "orchestrator-tests")
    original = tmp_path / "exp.yaml"
    original.write_text(PIPELINE)
    mesh = rubble_ply(tmp_path / "site.ply")
    result = CliRunner().invoke(app, ["add-terrain", "site_scan", "--mesh", str(mesh), "--pipeline", str(original)])
    assert result.exit_code == 0, result.output
    assert "site_scan" in {t.name for t in catalogue.list_terrains()}
    assert catalogue.terrain_fingerprint("site_scan")

    extended = tmp_path / "exp_site_scan.yaml"
    assert original.read_text() == PIPELINE  # the default writes a new file next to the original
    text = extended.read_text()
    assert text.startswith("# my experiment: keep this comment") and "# the first fine-tune" in text
    p = load_pipeline(extended)
    assert p.order[-2:] == ["finetune_site_scan", "evaluate_site_scan"]
    ft, ev = p.stages["finetune_site_scan"], p.stages["evaluate_site_scan"]
    assert ft.upstream() == ["finetune"] and ft.config.iterations == 7
    assert ft.config.terrains == pytest.approx({"walk": 0.2425, "climb": 0.2425, "parkour_line": 0.485,
                                                "site_scan": 0.03})
    assert ev.upstream() == ["finetune", "finetune_site_scan"]
    assert ev.config.terrains == ["walk", "climb", "parkour_line", "site_scan"] and ev.config.episodes == 5

    base = {r.id: r.key for r in plan(load_pipeline(original), Registry())}
    grown = {r.id: r.key for r in plan(p, Registry())}
    assert all(grown[s] == k for s, k in base.items())  # every existing stage keeps its key (and so its cache)

    again = CliRunner().invoke(app, ["add-terrain", "site_scan", "--mesh", str(mesh), "--pipeline",
                                     str(original), "--in-place", "--mix", "1", "--replace"])
    assert again.exit_code == 0, again.output
    in_place = load_pipeline(original)
    assert in_place.stages["finetune_site_scan"].config.terrains == {"site_scan": 1.0}


def test_add_terrain_refuses_a_pipeline_without_finetune_before_registering(tmp_path, parkour_home, test_kinds):
    path = tmp_path / "experts.yaml"
    path.write_text(textwrap.dedent("""\
        stages:
          expert_walk: {kind: t_expert}
        """))
    result = CliRunner().invoke(app, ["add-terrain", "site_scan", "--mesh", str(rubble_ply(tmp_path / "m.ply")),
                                      "--pipeline", str(path)])
    assert result.exit_code == 2
    assert result.stderr.strip() == f"error: {path}: no 'finetune' stage to continue from"
    assert "site_scan" not in {t.name for t in catalogue.list_terrains()}
    assert CliRunner().invoke(app, ["add-terrain", "x", "--pipeline", str(path)]).exit_code == 2  # no mesh/spec
