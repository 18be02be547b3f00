"""Hierarchical baseline config (torch-free): the shared high-level training (`stages.skills.config`) plus how
the high level shifts the command its chosen expert follows."""

from __future__ import annotations

from pydantic import Field

from stages.skills.config import HighLevelConfig


class HierarchicalConfig(HighLevelConfig):
    """Hoeller et al. 2023's hierarchy: per step the high level picks an expert and shifts the command it follows."""

    OUTPUT = "hierarchical"

    residual_scale: tuple[float, float, float, float] = Field(
        (1.0, 1.0, 1.0, 1.0), description="metres, metres, radians, seconds per unit of the command residual")
