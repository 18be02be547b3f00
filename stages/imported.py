"""`import`: a policy checkpoint directory from outside the registry (e.g. committed with the repository) as a
pipeline stage, so a pipeline can start from trained experts instead of training them.

The directory is what `parkour registry pack` writes: an artifact's files (policy.pt, config.json, curves.csv) plus
`lineage.json`, the record of the artifact and of every ancestor (name, version, content key, stage config), so the
imported artifact still says which runs it came from. Its identity is the digest of those files: a changed file is a
new artifact, and a `digest` pinned in the pipeline refuses anything but the files it names.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Literal

from pydantic import ValidationInfo, field_validator, model_validator

from registry.contract import LINEAGE_FILE, POLICY_ARTIFACT_KINDS, POLICY_FILE, bytes_digest, display_path, read_lineage
from stages.base import Stage, StageConfig, StageContext, StageOutput

__all__ = ["LINEAGE_FILE", "ImportConfig", "ImportStage", "display_path", "read_lineage"]

PolicyKind = Literal[POLICY_ARTIFACT_KINDS]  # a tuple subscript: Literal["expert", "foundation", ...]


class ImportConfig(StageConfig):
    """A packed policy directory; a relative `path` is read from the pipeline file's directory."""

    INPUTS = {}
    LIGHT = True  # OUTPUT: the kind its files are (output_kind)

    path: str
    kind: PolicyKind | None = None  # default: the kind lineage.json records
    # pin the files (registry.contract.bytes_digest); empty: whatever the directory holds now. The source's bytes, not
    # the behaviour digest: every load of the pipeline hashes each imported directory, and bytes are ~8x faster
    digest: str = ""

    @field_validator("path")
    @classmethod
    def _resolve(cls, v: str, info: ValidationInfo) -> str:
        p = Path(v).expanduser()
        if not p.is_absolute():
            p = Path((info.context or {}).get("base_dir", ".")) / p
        p = p.resolve()
        if not (p / POLICY_FILE).is_file():
            raise ValueError(f"{p}: no {POLICY_FILE} there (a directory written by `parkour registry pack`)")
        return str(p)

    @model_validator(mode="after")
    def _identity(self) -> "ImportConfig":
        lineage = read_lineage(Path(self.path))
        kind = self.kind or (lineage[0].get("kind") if lineage else None)
        if kind not in POLICY_ARTIFACT_KINDS:
            raise ValueError(f"{self.path}: set `kind` ({', '.join(POLICY_ARTIFACT_KINDS)}): no lineage.json names it")
        actual = bytes_digest(Path(self.path))
        if self.digest and not actual.startswith(self.digest):
            raise ValueError(f"{self.path}: files changed: digest {actual[:16]}, the pipeline pins {self.digest}")
        # frozen model: the resolved kind and digest become part of the config, i.e. of the content key
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "digest", actual)
        return self

    def output_kind(self) -> str | None:
        return self.kind


class ImportStage(Stage):
    kind = "import"
    Config = ImportConfig

    def run(self, ctx: StageContext) -> StageOutput:
        from stages.artifacts import policy_env_spec
        from stages.models_io import load_checkpoint

        cfg: ImportConfig = self.config
        src, out = Path(cfg.path), Path(ctx.output_dir)
        if bytes_digest(src) != cfg.digest:
            raise ValueError(f"{src}: files changed since the pipeline was loaded")
        infos = (load_checkpoint(src / POLICY_FILE).get("infos") or {})
        if "policy" not in infos:
            raise ValueError(f"{src / POLICY_FILE}: no infos['policy'] (not written by a parkour stage)")
        for f in src.iterdir():
            if f.is_file():
                shutil.copy2(f, out / f.name)
        lineage = read_lineage(src)
        origin = lineage[0] if lineage else {}
        return StageOutput(kind=cfg.kind, path=out, terrains=tuple(infos["policy"].get("terrains", ())),
                           env_spec=policy_env_spec(infos), metrics=dict(origin.get("metrics") or {}),
                           metadata={"imported_from": display_path(src), "origin": origin.get("ref", ""),
                                     "lineage": [r.get("ref", "") for r in lineage]})
