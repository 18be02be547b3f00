"""The pipeline file: pydantic v2 over YAML.

```yaml
name: full                        # optional, default: the file's stem (also the MLflow experiment)
name_prefix: ""                   # registered model names are name_prefix + stage id unless a stage sets `name`
executor: local                   # or {kind: ray, address: ...} / {kind: local, max_workers: 2, threads: 2}
robot: anymal_d_laptop            # the robot variant (sim/robots.yaml) of every stage that simulates
defaults:                         # per stage kind, merged under each stage's config (its `terrains` replace)
  expert: {num_envs: 4096}
stages:
  expert_climb: {kind: expert, config: {terrains: {climb: 1.0}}}
  expert_low_wall:
    kind: expert
    config: {terrains: {low_wall: 1.0}}
    inputs: {init_from: "${expert_climb}"}   # another stage's output, or a registry ref name@alias / name@v3
  finetune:                       # seeds and sweeps (orchestrator/expand.py): one stage per (point, seed)
    kind: finetune
    replicates: 3                 # or seeds: [0, 1, 2]; `replicates:` at the top applies to every stage
    sweep: {learning_rate: [1.0e-4, 3.0e-5]}
    inputs: {start: "${distill}"}   # seed k from seed k; "${stage[*]}" takes every seed and point as a list
comparisons:                      # `parkour compare`, `pipeline run --until-settled NAME`
  lr: {a: finetune-learning_rate_1e-4, b: finetune-learning_rate_3e-5, evaluation: evaluate, terrain: walk}
report:                           # optional: a comparison of methods in `parkour report` (pipelines/baselines.yaml)
  compare: {methods: {hierarchical: {pre-trained: hier_pre}}, terrain_sets: {expert terrains: [walk, climb]}}
```

A stage's `config` is typed by its kind: the loader validates it with `stages.base.config_class(kind)` — a union
discriminated by `kind` that stays open to plugin kinds (a static pydantic Union could not).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from registry.refs import Ref
from stages.base import StageConfig

STAGE_ID_PATTERN = r"^[A-Za-z][A-Za-z0-9_]*$"


class ExecutorSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["local", "ray"] = "local"
    max_workers: int | None = Field(None, ge=1)  # stages running at once; default: the thread budget
    threads: int | None = Field(None, ge=1)  # local: total CPU threads to share; default: os.cpu_count()
    address: str | None = None  # ray: cluster address; default $RAY_ADDRESS, else a local cluster


class StageSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kind: str
    config: dict[str, Any] = Field(default_factory=dict)
    inputs: dict[str, str | list[str]] = Field(default_factory=dict)
    name: str | None = Field(None, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")  # registered model name
    # fixed thread budget (torch's sums, so the floats, depend on it); default: a fair share of what is free
    threads: int | None = Field(None, ge=1)
    # seeds and sweeps (orchestrator/expand.py): one stage per (sweep point, seed)
    replicates: int | None = Field(None, ge=1, description="run this stage with seeds 0..N-1 (one group)")
    seeds: list[int] | None = Field(None, min_length=1, description="run this stage once per seed listed")
    sweep: dict[str, list[Any]] = Field(default_factory=dict, description="config field (dotted path) -> values: "
                                        "one stage per combination")


class CompareSpec(BaseModel):
    """A comparison of methods in the pipeline's report, in the layout of the paper's figure "Comparison of three
    skill combination methods": per start and terrain set, each method's mean RL training success over iterations
    (shaded from the set's worst to its best terrain), and the evaluations' mean success per method, start and set."""

    model_config = ConfigDict(extra="forbid")

    methods: dict[str, dict[str, str]] = Field(min_length=1, description="method -> start (e.g. pre-trained, from "
                                               "scratch) -> the id of the stage that trained it")
    terrain_sets: dict[str, list[str]] = Field(min_length=1, description="set name -> its terrains")
    smooth: int = Field(5, ge=1, description="iterations in the curves' moving average")


class ComparisonSpec(BaseModel):
    """Two replicate groups judged on one evaluation (`parkour compare`, `pipeline run --until-settled`)."""

    model_config = ConfigDict(extra="forbid")

    a: str = Field(description="the stage (or sweep point, e.g. finetune-learning_rate_3e-5) of arm a")
    b: str = Field(description="the stage (or sweep point) of arm b")
    evaluation: str = Field(description="the evaluate stage whose matrix holds both arms' seeds")
    terrain: str | None = Field(None, description="judge on this terrain; default: the IQM over every terrain")


class ReportSpec(BaseModel):
    """What `parkour report` adds for this pipeline beyond its matrices, lineage, curves and episodes."""

    model_config = ConfigDict(extra="forbid")

    compare: CompareSpec | None = None


class PipelineSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str | None = Field(None, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
    description: str = ""
    name_prefix: str = Field("", pattern=r"^([A-Za-z0-9][A-Za-z0-9_.\-]*)?$")
    executor: ExecutorSpec = Field(default_factory=ExecutorSpec)
    defaults: dict[str, dict[str, Any]] = Field(default_factory=dict)
    stages: dict[str, StageSpec] = Field(min_length=1)
    report: ReportSpec = Field(default_factory=ReportSpec)
    replicates: int | None = Field(None, ge=1, description="seeds 0..N-1 for every stage that sets none")
    seeds: list[int] | None = Field(None, min_length=1, description="these seeds for every stage that sets none")
    comparisons: dict[str, ComparisonSpec] = Field(default_factory=dict, description="named comparisons of groups")
    robot: str | None = Field(None, description="the robot variant (sim/robots.yaml) every stage that simulates "
                              "runs: its `env.robot` unless the stage or its kind's defaults name another")

    @field_validator("robot")
    @classmethod
    def _known_robot(cls, v: str | None) -> str | None:
        from sim.variants import known_variant

        return v if v is None else known_variant(v).name

    @field_validator("executor", mode="before")
    @classmethod
    def _executor_shorthand(cls, v: Any) -> Any:
        return {"kind": v} if isinstance(v, str) else v


@dataclass(frozen=True)
class StageRef:
    """`${stage_id}`: the artifact another stage of this pipeline produces; `${stage_id[*]}` (`group`): every seed
    and sweep point of it, as a list."""

    stage: str
    group: bool = False

    def __str__(self) -> str:
        return "${" + self.stage + ("[*]" if self.group else "") + "}"


InputRef = StageRef | Ref


@dataclass
class Stage:
    id: str
    kind: str
    config: StageConfig
    inputs: dict[str, InputRef | list[InputRef]]
    artifact_name: str
    threads: int | None = None
    raw_config: dict[str, Any] = field(default_factory=dict)  # as written in the file (add-terrain copies it)
    where: dict[str, str] = field(default_factory=dict)  # input name -> "file:line", for errors found after loading
    # a member of a replicate group / sweep (orchestrator/expand.py): its YAML stage, group name, seed, sweep values
    base: str = ""
    group: str = ""
    seed: int | None = None
    point: dict[str, Any] = field(default_factory=dict)
    group_seeds: tuple[int, ...] = ()
    gathered: tuple[str, ...] = ()  # upstream stages read as part of a whole group (`${x[*]}`): one may be missing

    def input_refs(self) -> list[InputRef]:
        out: list[InputRef] = []
        for v in self.inputs.values():
            out.extend(v if isinstance(v, list) else [v])
        return out

    def upstream(self) -> list[str]:
        return list(dict.fromkeys(r.stage for r in self.input_refs() if isinstance(r, StageRef)))


@dataclass
class Pipeline:
    name: str
    file: str
    stages: dict[str, Stage]
    order: list[str]  # topological, file order among independent stages
    executor: ExecutorSpec
    spec: PipelineSpec | None = None
    groups: dict[str, list[str]] = field(default_factory=dict)  # YAML stage or sweep point -> its expanded stages

    def members(self, ids: set[str]) -> set[str]:
        """Stage ids with every group name (a replicated or swept YAML stage) replaced by its expanded stages."""
        return {m for i in ids for m in self.groups.get(i, [i])}

    def children(self, stage_id: str) -> list[str]:
        return [s for s in self.order if stage_id in self.stages[s].upstream()]

    def only(self, targets: set[str]) -> "Pipeline":
        """The sub-pipeline that makes `targets`: them and every stage they (transitively) read from."""
        targets = self.members(set(targets))
        unknown = set(targets) - set(self.stages)
        if unknown:
            raise KeyError(f"--stage: no stage {', '.join(sorted(unknown))} in {self.file}")
        keep, todo = set(), list(targets)
        while todo:
            sid = todo.pop()
            if sid not in keep:
                keep.add(sid)
                todo.extend(self.stages[sid].upstream())
        return replace(self, stages={s: self.stages[s] for s in self.order if s in keep},
                       order=[s for s in self.order if s in keep])

    def descendants(self, stage_ids: list[str] | set[str]) -> set[str]:
        out, todo = set(), list(stage_ids)
        while todo:
            for c in self.children(todo.pop()):
                if c not in out:
                    out.add(c)
                    todo.append(c)
        return out
