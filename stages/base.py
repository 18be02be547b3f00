"""The contract between stages and the orchestrator.

A stage has a frozen pydantic config, typed inputs (resolved artifacts) and `run(ctx) -> StageOutput`. It never
imports the orchestrator or the registry: it reads inputs from local directories, writes checkpoints and metrics
through `ctx`, and returns an output directory the driver registers. Workers never touch MLflow (SQLite locks under
concurrent writers); the driver is the only registry writer.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal, Protocol

from pydantic import BaseModel, ConfigDict

from registry.contract import ARTIFACT_KINDS  # defined with the artifact files

ARITIES = ("one", "many", "optional")


@dataclass(frozen=True)
class Input:
    """One input a stage kind takes: how many artifacts ("one"; "many": a list of one or more; "optional": zero or
    one) and which artifact kinds (`registry.contract.ARTIFACT_KINDS`; empty: any). The loader checks a pipeline
    against it before any work, and the engine every artifact an input resolves to."""

    arity: Literal["one", "many", "optional"]
    accepts: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.arity not in ARITIES:
            raise TypeError(f"input arity {self.arity!r}: one of {ARITIES}")
        if unknown := [k for k in self.accepts if k not in ARTIFACT_KINDS]:
            raise TypeError(f"input accepts unknown artifact kinds {unknown}; known: {ARTIFACT_KINDS}")


class StageConfig(BaseModel):
    """Base of every stage config: frozen and strict, so a typo in YAML is an error, not a silent default."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    # Everything the orchestrator knows of a kind before it runs is declared here, on its torch-free config.
    # Inputs the stage accepts: name -> Input(arity, accepted artifact kinds); a bare arity string accepts any kind.
    # None accepts any inputs (the stage checks them at run time).
    INPUTS: ClassVar[dict[str, Input | str] | None] = None
    # The artifact kind the stage registers (registry.contract.ARTIFACT_KINDS); None: known only once it has run.
    OUTPUT: ClassVar[str | None] = None
    # Fields a stage's own value replaces whole instead of being merged into the pipeline defaults' value: a terrain
    # mix of {climb_down_stones: 1.0} under defaults of {walk: 0.3, ...} means that terrain alone, not one more.
    REPLACED: ClassVar[tuple[str, ...]] = ()
    # A stage that only copies and registers files (no simulation, no training): it runs beside the others without
    # a share of the threads, so a training stage that becomes ready meanwhile is not left with one core.
    LIGHT: ClassVar[bool] = False

    seed: int = 0

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        # a bad declaration fails when its module is imported, not when a pipeline first uses the input
        super().__pydantic_init_subclass__(**kwargs)
        declared_inputs(cls)
        if cls.OUTPUT is not None and cls.OUTPUT not in ARTIFACT_KINDS:
            raise TypeError(f"{cls.__name__}.OUTPUT: unknown artifact kind {cls.OUTPUT!r}; known: {ARTIFACT_KINDS}")

    def output_kind(self) -> str | None:
        """The artifact kind this stage registers, if known before it runs (`import`: the kind its files are)."""
        return self.OUTPUT

    def env_spec(self) -> dict[str, Any]:
        """The observation/action layout this config trains against (part of the content key). Torch-free: the
        orchestrator calls it to decide what is cached without importing the stage."""
        return {}


@dataclass(frozen=True)
class InputArtifact:
    """A resolved input: what the registry knows of an artifact, plus the local directory holding its files."""

    name: str
    version: int
    kind: str
    path: Path
    terrains: tuple[str, ...] = ()
    content_key: str = ""
    env_spec: dict[str, Any] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def ref(self) -> str:
        return f"{self.name}@v{self.version}"


@dataclass
class StageOutput:
    """What a stage hands back: a directory of finished files and what the registry should record about it."""

    kind: str
    path: Path
    terrains: tuple[str, ...] = ()
    env_spec: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in ARTIFACT_KINDS:
            raise ValueError(f"unknown artifact kind {self.kind!r}; expected one of {ARTIFACT_KINDS}")


class StageContext(Protocol):
    """What the orchestrator gives a running stage."""

    workdir: Path  # persists across crashes of this stage (same content key): resume from here
    output_dir: Path  # empty directory for the finished artifact's files
    inputs: dict[str, InputArtifact | list[InputArtifact]]
    num_threads: int

    def log_metrics(self, metrics: dict[str, float], step: int) -> None: ...

    def log_params(self, params: dict[str, Any]) -> None: ...

    def progress(self, step: int, total: int, **fields: float) -> None: ...

    def checkpoint_path(self) -> Path:
        """Where the stage writes its resumable checkpoint (inside workdir)."""
        ...


class Stage(ABC):
    kind: ClassVar[str]
    Config: ClassVar[type[StageConfig]]

    def __init__(self, config: StageConfig):
        if not isinstance(config, self.Config):
            raise TypeError(f"stage {self.kind}: expected {self.Config.__name__}, got {type(config).__name__}")
        self.config = config

    @abstractmethod
    def run(self, ctx: StageContext) -> StageOutput: ...


# kind -> ("module:Stage", "module:Config"), imported lazily: configs live in torch-free `config.py` modules so the
# orchestrator can validate a pipeline (and `parkour --help` stays fast) without importing torch or mujoco.
STAGE_KINDS: dict[str, tuple[str, str]] = {
    "expert": ("stages.expert.stage:ExpertStage", "stages.expert.config:ExpertConfig"),
    "distill": ("stages.distill.stage:DistillStage", "stages.distill.config:DistillConfig"),
    "finetune": ("stages.finetune.stage:FinetuneStage", "stages.finetune.config:FinetuneConfig"),
    "evaluate": ("stages.evaluate.stage:EvaluateStage", "stages.evaluate.config:EvaluateConfig"),
    "import": ("stages.imported:ImportStage", "stages.imported:ImportConfig"),
    "hierarchical": ("stages.hierarchical.stage:HierarchicalStage", "stages.hierarchical.config:HierarchicalConfig"),
    "vae": ("stages.vae.stage:VAEStage", "stages.vae.config:VAEConfig"),
    "record": ("stages.record.stage:RecordStage", "stages.record.config:RecordConfig"),
}
# the kinds this package ships; register_stage_kind adds plugins' and tests' beside them
BUILT_IN_KINDS = frozenset(STAGE_KINDS)


def _path(obj: type) -> str:
    return f"{obj.__module__}:{obj.__qualname__}"


def register_stage_kind(kind: str, stage: str | type[Stage], config: str | type[StageConfig]) -> None:
    """Add a stage kind (plugins, tests): classes or "module:Class" strings."""
    STAGE_KINDS[kind] = (stage if isinstance(stage, str) else _path(stage),
                         config if isinstance(config, str) else _path(config))


def _load(target: str) -> Any:
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def _entry(kind: str) -> tuple[str, str]:
    if kind not in STAGE_KINDS:
        raise KeyError(f"unknown stage kind {kind!r}; known: {', '.join(sorted(STAGE_KINDS))}")
    return STAGE_KINDS[kind]


def declared_inputs(cls: type[StageConfig]) -> dict[str, Input] | None:
    """A config's `INPUTS` with bare arity strings as `Input`s that accept any artifact kind."""
    if cls.INPUTS is None:
        return None
    return {name: spec if isinstance(spec, Input) else Input(spec) for name, spec in cls.INPUTS.items()}


def input_kind_error(kind: str, input_name: str, artifact: str, artifact_kind: str) -> str:
    """"" when a `kind` stage may read an `artifact_kind` artifact as `input_name`, else why not."""
    spec = (declared_inputs(config_class(kind)) or {}).get(input_name) if kind in STAGE_KINDS else None
    if spec is None or not spec.accepts or artifact_kind in spec.accepts:
        return ""
    return (f"input {input_name!r} of a {kind} stage takes {' or '.join(spec.accepts)} artifacts; "
            f"{artifact} is a{'n' * (artifact_kind[:1] in 'aeiou')} {artifact_kind}")


def stage_class(kind: str) -> type[Stage]:
    return _load(_entry(kind)[0])


def config_class(kind: str) -> type[StageConfig]:
    return _load(_entry(kind)[1])
