"""The hierarchical baseline (the paper's skill-combination comparison, Hoeller et al. 2023).

A high-level student (proprioception, command, depth) chooses at every policy step which frozen expert acts and
shifts the command it follows (`stages.hierarchical.model`); the executed action is the chosen expert's. PPO trains
the high level on the `terrains` mix; `pretrain: true` first trains it by DAgger towards the one-hot of each env's
terrain expert on the experts' terrains (the distillation setup with the output adapted, as the paper does).
"""

from __future__ import annotations

from pathlib import Path

from stages.artifacts import policy_env_spec
from stages.base import Stage, StageContext, StageOutput
from stages.experts import expert_inputs, expert_terrains, read_experts
from stages.skills.compose import LowLevel, metrics, train_high_level, write_composed
from stages.hierarchical.config import HierarchicalConfig
from stages.teacher import teacher_state_dict

SKILLS_CLASS = "stages.hierarchical.model:ExpertSkills"
LABELS_CLASS = "stages.hierarchical.model:SkillLabels"
DISTRIBUTION_CLASS = "stages.hierarchical.model:SkillDistribution"


class HierarchicalStage(Stage):
    kind = "hierarchical"
    Config = HierarchicalConfig

    def run(self, ctx: StageContext) -> StageOutput:
        from stages.hierarchical.model import skill_loss

        cfg: HierarchicalConfig = self.config
        inputs = expert_inputs(ctx, self.kind)
        experts = read_experts(inputs)
        k = len(experts)
        specs = [e.spec for e in experts]
        state = teacher_state_dict(experts)
        low = LowLevel(
            cfg={"class_name": SKILLS_CLASS, "experts": specs, "residual_scale": list(cfg.residual_scale)},
            state_dict=state, teacher_class=LABELS_CLASS, teacher_kwargs={}, teacher_state=state,
            distribution=lambda std, learn: {"class_name": DISTRIBUTION_CLASS, "num_skills": k, "init_std": std,
                                             "learn_std": learn},
            loss=lambda dim: skill_loss(k))
        ctx.log_params({"terrains": ",".join(cfg.terrains), "experts": ",".join(e.name for e in experts),
                        "pretrain": cfg.pretrain, "num_envs": cfg.num_envs, "iterations": cfg.iterations})
        trained = train_high_level(ctx, cfg, experts, inputs, low,
                                   cfg.pretrain_terrains or expert_terrains(experts))
        out = Path(ctx.output_dir)
        infos = write_composed(out, cfg, trained, low)
        curves = trained["curves"]
        return StageOutput(kind="hierarchical", path=out, terrains=tuple(cfg.terrains),
                           env_spec=policy_env_spec(infos), metrics=metrics(curves, cfg.success_window),
                           metadata={"parents": [a.ref for a in inputs], "pretrain": cfg.pretrain})

