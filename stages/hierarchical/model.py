"""The hierarchical baseline's pieces (Hoeller et al. 2023): the high-level action, the frozen experts it commands,
and the one-hot labels of its pre-training.

High-level action, per policy step: K skill scores (which expert acts) and a command residual (dx, dy, dpsi, dt)
added to the env's command before the chosen expert reads it. The command is passed through with a learned residual
rather than replaced: at residual 0 a policy that picks each terrain's expert *is* the distillation's teacher, so the
one-hot pre-training reproduces it, and PPO explores commands around the task's instead of relearning navigation.

`SkillDistribution` is an rsl_rl distribution over that vector: categorical over the K scores (a sample is the
one-hot of the drawn skill) and Gaussian over the residual. `ExpertSkills` executes it: every expert acts on the
(shifted) command and the arg-max skill's action is kept (all experts run, so the graph exports without branches).
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn as nn
from tensordict import TensorDict
from torch.distributions import Normal

from rsl_rl.modules.distribution import Distribution

from sim.layout import COMMAND
from stages.teacher import MultiExpertTeacher, build_expert_actor

RESIDUAL_DIM = 4  # dx, dy (m, base yaw frame), dpsi (rad), dt (s)
_POS, _HEADING, _TIME = COMMAND.slice("target_pos"), COMMAND.slice("heading_error"), COMMAND.slice("time_left")


class SkillDistribution(Distribution):
    """Categorical skill choice x Gaussian command residual, over one (K + 4)-vector (rsl_rl `Distribution`)."""

    def __init__(self, output_dim: int, num_skills: int, init_std: float = 0.2, learn_std: bool = True) -> None:
        super().__init__(output_dim)
        if output_dim != num_skills + RESIDUAL_DIM:
            raise ValueError(f"skill distribution: output_dim {output_dim} != {num_skills} skills + {RESIDUAL_DIM}")
        self.num_skills = num_skills
        self.std_param = nn.Parameter(torch.full((RESIDUAL_DIM,), float(init_std)), requires_grad=learn_std)
        self._logits: torch.Tensor | None = None
        self._normal: Normal | None = None

    def update(self, mlp_output: torch.Tensor) -> None:
        logits, mean = mlp_output[..., :self.num_skills], mlp_output[..., self.num_skills:]
        self._logits = torch.log_softmax(logits, dim=-1)
        self._normal = Normal(mean, self.std_param.clamp(1e-6, 1e6).expand_as(mean))

    def sample(self) -> torch.Tensor:
        skill = torch.distributions.Categorical(logits=self._logits).sample()
        one_hot = nn.functional.one_hot(skill, self.num_skills).to(self._logits.dtype)
        return torch.cat([one_hot, self._normal.sample()], dim=-1)

    def deterministic_output(self, mlp_output: torch.Tensor) -> torch.Tensor:
        return mlp_output  # scores (arg-max = the mode) and the residual's mean

    def as_deterministic_output_module(self) -> nn.Module:
        return nn.Identity()

    @property
    def input_dim(self) -> int:
        return self.output_dim

    @property
    def mean(self) -> torch.Tensor:
        # the skill probabilities beside the residual mean (what rsl_rl logs and stores)
        return torch.cat([self._logits.exp(), self._normal.mean], dim=-1)

    @property
    def std(self) -> torch.Tensor:
        return self._normal.stddev

    @property
    def entropy(self) -> torch.Tensor:
        categorical = -(self._logits.exp() * self._logits).sum(-1)
        return categorical + self._normal.entropy().sum(-1)

    @property
    def params(self) -> tuple[torch.Tensor, ...]:
        return (self._logits, self._normal.mean, self._normal.stddev)

    def log_prob(self, outputs: torch.Tensor) -> torch.Tensor:
        one_hot, residual = outputs[..., :self.num_skills], outputs[..., self.num_skills:]
        return (one_hot * self._logits).sum(-1) + self._normal.log_prob(residual).sum(-1)

    def kl_divergence(self, old_params: tuple[torch.Tensor, ...], new_params: tuple[torch.Tensor, ...]) -> torch.Tensor:
        old_logits, old_mean, old_std = old_params
        new_logits, new_mean, new_std = new_params
        categorical = (old_logits.exp() * (old_logits - new_logits)).sum(-1)
        gaussian = torch.distributions.kl_divergence(Normal(old_mean, old_std), Normal(new_mean, new_std)).sum(-1)
        return categorical + gaussian


def shifted_command(command: torch.Tensor, residual: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """The env's command moved by the residual (scaled): target x/y, heading error angle, time left."""
    r = residual * scale
    pos = command[..., _POS]
    pos = torch.cat([pos[..., :2] + r[..., :2], pos[..., 2:]], dim=-1)
    sin, cos = command[..., _HEADING.start:_HEADING.start + 1], command[..., _HEADING.start + 1:_HEADING.stop]
    angle = torch.atan2(sin, cos) + r[..., 2:3]
    return torch.cat([pos, torch.sin(angle), torch.cos(angle), command[..., _TIME] + r[..., 3:4]], dim=-1)


class ExpertSkills(nn.Module):
    """The frozen low level: the chosen expert's joint actions for the command the high level gives it."""

    def __init__(self, obs: TensorDict, experts: list[dict[str, Any]],
                 residual_scale: tuple[float, ...] | list[float] = (1.0, 1.0, 1.0, 1.0)) -> None:
        super().__init__()
        if len(residual_scale) != RESIDUAL_DIM:
            raise ValueError(f"hierarchical: residual_scale needs {RESIDUAL_DIM} values (dx, dy, dpsi, dt)")
        self.expert_names = [e["name"] for e in experts]
        self.experts = nn.ModuleList(build_expert_actor(e, obs, list(obs.keys()), 12, "hierarchical")
                                     for e in experts)
        self.expert_groups = [list(e["obs_groups"]) for e in experts]
        self.obs_groups = list(dict.fromkeys(g for gs in self.expert_groups for g in gs))
        self.register_buffer("residual_scale", torch.tensor([float(s) for s in residual_scale]), persistent=False)
        self.input_dim = len(experts) + RESIDUAL_DIM

    def forward(self, obs: dict[str, torch.Tensor] | TensorDict, high: torch.Tensor) -> torch.Tensor:
        k = len(self.experts)
        shifted = dict((g, obs[g]) for g in self.obs_groups)
        shifted["command"] = shifted_command(obs["command"], high[..., k:], self.residual_scale)
        actions = torch.stack([e({g: shifted[g] for g in groups})
                               for e, groups in zip(self.experts, self.expert_groups)], dim=1)  # (N, K, 12)
        pick = nn.functional.one_hot(high[..., :k].argmax(-1), k).to(actions.dtype)
        return (actions * pick.unsqueeze(-1)).sum(1)


class SkillLabels(MultiExpertTeacher):
    """Pre-training labels: the one-hot of each env's terrain expert and a zero residual (the distillation setup)."""

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 **kwargs: Any) -> None:
        super().__init__(obs, obs_groups, obs_set, 12, **kwargs)
        self.label_dim = output_dim

    def forward(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: Any = None,
                stochastic_output: bool = False) -> torch.Tensor:
        which = self.expert_index(obs)
        one_hot = nn.functional.one_hot(which, len(self.experts)).float()
        return torch.cat([one_hot, one_hot.new_zeros(one_hot.shape[0], self.label_dim - one_hot.shape[1])], dim=-1)


def skill_loss(num_skills: int):
    """Cross-entropy of the skill scores against the one-hot label, plus the residual's squared error."""

    def loss(output: torch.Tensor, label: torch.Tensor) -> torch.Tensor:
        ce = nn.functional.cross_entropy(output[..., :num_skills].reshape(-1, num_skills),
                                         label[..., :num_skills].reshape(-1, num_skills).argmax(-1))
        return ce + nn.functional.mse_loss(output[..., num_skills:], label[..., num_skills:])

    return loss
