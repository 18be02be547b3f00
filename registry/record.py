"""What the registry knows about one artifact version."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any



@dataclass
class ArtifactRecord:
    name: str
    version: int
    kind: str  # expert | foundation | finetuned | evaluation
    content_key: str
    digest: str  # hash of the artifact's files: what a consumer's content key depends on
    path: str  # local directory holding the files
    terrains: tuple[str, ...] = ()
    env_spec: dict[str, Any] = field(default_factory=dict)
    parents: tuple[str, ...] = ()  # refs (name@vN) of the inputs it was made from
    metrics: dict[str, float] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    stage_kind: str = ""
    stage_id: str = ""
    pipeline: str = ""
    model_id: str = ""  # MLflow LoggedModel id
    run_id: str = ""  # MLflow run of the stage that made it
    created: float = 0.0
    aliases: tuple[str, ...] = ()

    @property
    def ref(self) -> str:
        return f"{self.name}@v{self.version}"

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["ref"] = self.ref
        out["terrains"], out["parents"], out["aliases"] = list(self.terrains), list(self.parents), list(self.aliases)
        return out

    def summary(self) -> dict[str, Any]:
        """The `registry list --json` row."""
        return {"name": self.name, "version": self.version, "kind": self.kind, "aliases": list(self.aliases),
                "parents": list(self.parents), "content_key": self.content_key, "metrics": dict(self.metrics),
                "terrains": list(self.terrains)}
