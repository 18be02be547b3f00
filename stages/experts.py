"""What the kinds that learn from the terrain experts share (distill, hierarchical, vae): reading the `experts`
input, the world their terrains make, and DAgger's share of envs that act with the student's mean."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from stages.artifacts import POLICY_FILE, trained_on
from stages.base import InputArtifact, StageContext
from stages.teacher import ExpertCheckpoint, read_expert


def expert_inputs(ctx: StageContext, stage: str = "distill") -> list[InputArtifact]:
    experts = ctx.inputs.get("experts")
    if experts is None:
        raise ValueError(f"{stage}: input 'experts' is missing (a list of expert artifacts)")
    experts = experts if isinstance(experts, list) else [experts]
    if not experts:
        raise ValueError(f"{stage}: input 'experts' is empty")
    wrong = [f"{e.ref} ({e.kind})" for e in experts if e.kind and e.kind != "expert"]
    if wrong:
        raise ValueError(f"{stage}: inputs.experts must be expert artifacts; got {wrong}")
    return experts


def read_experts(inputs: list[InputArtifact]) -> list[ExpertCheckpoint]:
    # the artifact's ref names the expert (unique even for two versions of one name); its terrains override the file's
    return [read_expert(Path(a.path) / POLICY_FILE, name=a.ref, terrains=list(a.terrains) or None) for a in inputs]


def expert_terrains(experts: list[ExpertCheckpoint]) -> dict[str, float]:
    """Every expert terrain at equal fractions (the distillation's default world)."""
    return {t: 1.0 for t in dict.fromkeys(t for e in experts for t in e.spec["terrains"])}


def world_terrains(cfg: Any, experts: list[ExpertCheckpoint], stage: str = "distill") -> dict[str, float]:
    """`cfg.terrains`, or every expert terrain at equal fractions; refuses a terrain no expert covers."""
    covered = list(expert_terrains(experts))
    terrains = dict(cfg.terrains) if cfg.terrains is not None else expert_terrains(experts)
    orphans = [t for t in terrains if t not in covered]
    if orphans:
        raise ValueError(f"{stage}: config.terrains {orphans} have no expert; the experts "
                         f"{[e.name for e in experts]} cover {covered}")
    return terrains


def teacher_ranges(cfg: Any, inputs: list[InputArtifact], experts: list[ExpertCheckpoint],
                   terrains: dict[str, float]) -> Any:
    """The config with each terrain the pipeline gives no difficulty range (no `env.difficulty_ranges` entry and no
    `env.difficulty_range`) on the range its expert trained it on (the expert's config.json): the student learns a
    skill on the rows where its teacher has it, and a pipeline need not repeat every expert's range."""
    if "difficulty_range" in cfg.env.model_fields_set:
        return cfg
    ranges = dict(cfg.env.given().get("difficulty_ranges") or {})
    for a, e in zip(inputs, experts):
        trained = trained_on(Path(a.path))
        for t in e.spec["terrains"]:
            if t in terrains and t in trained:
                ranges.setdefault(t, list(trained[t]))
    if not ranges:
        return cfg
    return cfg.model_copy(update={"env": cfg.env.with_values(difficulty_ranges=ranges)})


def deterministic_envs(cfg: Any, num_envs: int, device: str = "cpu") -> torch.Tensor | None:
    """A fixed share (`cfg.deterministic_fraction`, drawn with `cfg.seed`) of the envs that act without noise (None
    for none), the same on every device."""
    k = round(cfg.deterministic_fraction * num_envs)
    if k == 0:
        return None
    mask = torch.zeros(num_envs, dtype=torch.bool)
    mask[torch.randperm(num_envs, generator=torch.Generator().manual_seed(cfg.seed))[:k]] = True
    return mask.to(device)
