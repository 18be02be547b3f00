"""Evaluation: every input policy on every terrain, N roll-outs at a fixed difficulty -> the Table-3 matrix.

Output (kind "evaluation"): matrix.json / matrix.csv / matrix.md, metrics `success/<policy>/<terrain>`, and
metadata["per_policy"] = {policy ref: {terrain: rate}} so the driver can attach each policy's rates to its artifact.
Policies reading the same observations run side by side in one env per terrain (`runner`); finished cells are kept
in the work directory's `cells.jsonl`, so a restarted stage evaluates only the cells it had not finished.
"""

from __future__ import annotations

import json
from pathlib import Path

from stages.base import InputArtifact, Stage, StageContext, StageOutput
from stages.evaluate.cells import CELLS_FILE, CellRecord, CellStore
from stages.evaluate.config import EvaluateConfig
from stages.evaluate.runner import EvalPolicy, evaluate_matrix
from stages.evaluate.table import EVALUATED_PREFIX, Cell, SuccessMatrix

MATRIX_FILES = ("matrix.json", "matrix.csv", "matrix.md")


def policy_labels(policies: list[InputArtifact]) -> list[str]:
    """Column names: a `label` from the artifact's metadata (e.g. the paper's π_w), else its name; refs on clashes."""
    labels = [str(p.metadata.get("label") or p.name) for p in policies]
    if len(set(labels)) != len(labels):
        labels = [p.ref for p in policies]
    return labels


def difficulty_note(cfg: EvaluateConfig) -> str:
    own = ", ".join(f"`{t}` {d:g}" for t, d in cfg.terrain_difficulty.items() if t in cfg.terrains)
    return (f"\nDifficulty {cfg.difficulty:g}" + (f" ({own})" if own else "") + f", {cfg.episodes} roll-outs a cell, "
            f"each on a course of its own from {cfg.num_tiles} random tiles; 95 % Wilson intervals in brackets.\n")


def write_matrix(matrix: SuccessMatrix, out: Path, note: str = "") -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, text in zip(MATRIX_FILES, (matrix.to_json(), matrix.to_csv(), matrix.to_markdown() + note)):
        (out / name).write_text(text)


class EvaluateStage(Stage):
    kind = "evaluate"
    Config = EvaluateConfig

    def run(self, ctx: StageContext) -> StageOutput:
        from stages.policy import read_policy
        from stages.evaluate.trained import zero_notes

        cfg: EvaluateConfig = self.config
        policies = ctx.inputs.get("policies")
        policies = [policies] if isinstance(policies, InputArtifact) else list(policies or [])
        if not policies:
            raise ValueError("evaluate: inputs.policies is empty; give one or more policy artifacts")
        labels = policy_labels(policies)
        ctx.log_params({"terrains": ",".join(cfg.terrains), "difficulty": cfg.difficulty, "episodes": cfg.episodes,
                        "num_envs": cfg.num_envs, "max_envs": cfg.max_envs, "workers": cfg.workers,
                        "policies": ",".join(p.ref for p in policies)})
        columns = [EvalPolicy(inp.ref, label, read_policy(inp.path, label)) for inp, label in zip(policies, labels)]
        index = {(p.ref, t): i * len(cfg.terrains) + j  # a cell's metric step: its place in the matrix
                 for i, p in enumerate(columns) for j, t in enumerate(cfg.terrains)}

        def on_cell(p: EvalPolicy, terrain: str, rec: CellRecord) -> None:
            ctx.log_metrics({f"success/{p.label}/{terrain}": rec.success_rate}, index[(p.ref, terrain)])

        def progress(done: int, total: int, fields: dict[str, float]) -> None:
            ctx.progress(done, total, **fields)

        store = CellStore(Path(ctx.workdir) / CELLS_FILE)
        found = evaluate_matrix(cfg, columns, store, threads=max(1, int(getattr(ctx, "num_threads", 1) or 1)),
                                on_cell=on_cell, progress=progress)
        cells, metrics, per_policy = [], {}, {}
        for p in columns:  # policy-major, terrains in config order: the matrix files' order
            per_policy[p.ref] = {}
            for terrain in cfg.terrains:
                rec = found[(p.ref, terrain)]
                cells.append(Cell(p.label, terrain, rec.success_rate, rec.counted, rec.distinct_courses))
                metrics[f"success/{p.label}/{terrain}"] = rec.success_rate
                per_policy[p.ref][terrain] = rec.success_rate

        # a pipeline that imports checkpoints: which columns it trained itself, which it only evaluates
        imported = {label: bool(p.metadata.get("imported_from")) for label, p in zip(labels, policies)}
        groups = {k: "imported" if v else "trained here" for k, v in imported.items()} if any(imported.values()) else {}
        matrix = SuccessMatrix(cells, policies=labels, terrains=list(cfg.terrains), column_groups=groups)
        notes = zero_notes(matrix, {label: (p.kind, Path(p.path)) for label, p in zip(labels, policies)},
                           cfg.difficulty_of)
        out = Path(ctx.output_dir)
        write_matrix(matrix, out, difficulty_note(cfg) + "".join(f"\n{n}\n" for n in notes))
        (out / "config.json").write_text(json.dumps({"stage": cfg.model_dump(mode="json"),
                                                     "policies": dict(zip(labels, (p.ref for p in policies)))},
                                                    indent=2))
        return StageOutput(kind="evaluation", path=out, terrains=tuple(cfg.terrains), metrics=metrics,
                           metadata={"parents": [p.ref for p in policies], "per_policy": per_policy,
                                     # what the driver attaches to each evaluated policy's own version
                                     "policy_metrics": {ref: {f"{EVALUATED_PREFIX}{t}": r for t, r in rates.items()}
                                                        for ref, rates in per_policy.items()},
                                     "labels": dict(zip(labels, (p.ref for p in policies))),
                                     "difficulty": cfg.difficulty, "episodes": cfg.episodes, "tiles": cfg.num_tiles,
                                     "terrain_difficulty": dict(cfg.terrain_difficulty)})
