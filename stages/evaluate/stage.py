"""Evaluation: every input policy on every terrain, N roll-outs at a fixed difficulty -> the Table-3 matrix.

Output (kind "evaluation"): matrix.json / matrix.csv / matrix.md, metrics `success/<policy>/<terrain>`, and
metadata["per_policy"] = {policy ref: {terrain: rate}} so the driver can attach each policy's rates to its artifact.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import torch

from stages.base import InputArtifact, Stage, StageContext, StageOutput
from stages.evaluate.config import EvaluateConfig
from stages.evaluate.rollout import success_rate
from stages.evaluate.table import Cell, SuccessMatrix

MATRIX_FILES = ("matrix.json", "matrix.csv", "matrix.md")


def policy_labels(policies: list[InputArtifact]) -> list[str]:
    """Column names: a `label` from the artifact's metadata (e.g. the paper's π_w), else its name; refs on clashes."""
    labels = [str(p.metadata.get("label") or p.name) for p in policies]
    if len(set(labels)) != len(labels):
        labels = [p.ref for p in policies]
    return labels


def write_matrix(matrix: SuccessMatrix, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, text in zip(MATRIX_FILES, (matrix.to_json(), matrix.to_csv(), matrix.to_markdown())):
        (out / name).write_text(text)


class EvaluateStage(Stage):
    kind = "evaluate"
    Config = EvaluateConfig

    def run(self, ctx: StageContext) -> StageOutput:
        from sim.env import ParkourEnv
        from stages.evaluate.policy import read_policy

        cfg: EvaluateConfig = self.config
        policies = ctx.inputs.get("policies")
        policies = [policies] if isinstance(policies, InputArtifact) else list(policies or [])
        if not policies:
            raise ValueError("evaluate: inputs.policies is empty; give one or more policy artifacts")
        labels = policy_labels(policies)
        ctx.log_params({"terrains": ",".join(cfg.terrains), "difficulty": cfg.difficulty, "episodes": cfg.episodes,
                        "num_envs": cfg.num_envs, "policies": ",".join(p.ref for p in policies)})

        cells, metrics, per_policy = [], {}, {}
        total, step, t0 = len(policies) * len(cfg.terrains), 0, time.monotonic()
        for inp, label in zip(policies, labels):
            artifact = read_policy(inp.path, label)
            per_policy[inp.ref] = {}
            for terrain in cfg.terrains:
                torch.manual_seed(cfg.seed)  # every (policy, terrain) sees the same tiles and noise
                env = ParkourEnv(cfg.env_config(terrain, artifact.env_obs_groups()))
                policy = artifact.build(env.get_observations(), f"policy {inp.ref}")
                rate, n = success_rate(policy, env, cfg.episodes)
                cells.append(Cell(label, terrain, rate, n))
                metrics[f"success/{label}/{terrain}"] = rate
                per_policy[inp.ref][terrain] = rate
                step += 1
                ctx.log_metrics({f"success/{label}/{terrain}": rate}, step)
                ctx.progress(step, total, success=sum(metrics.values()) / len(metrics),
                             episodes_per_s=sum(c.episodes for c in cells) / max(time.monotonic() - t0, 1e-9))

        matrix = SuccessMatrix(cells, policies=labels, terrains=list(cfg.terrains))
        out = Path(ctx.output_dir)
        write_matrix(matrix, out)
        (out / "config.json").write_text(json.dumps({"stage": cfg.model_dump(mode="json"),
                                                     "policies": dict(zip(labels, (p.ref for p in policies)))},
                                                    indent=2))
        return StageOutput(kind="evaluation", path=out, terrains=tuple(cfg.terrains), metrics=metrics,
                           metadata={"parents": [p.ref for p in policies], "per_policy": per_policy,
                                     "labels": dict(zip(labels, (p.ref for p in policies))),
                                     "difficulty": cfg.difficulty, "episodes": cfg.episodes})
