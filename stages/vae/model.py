"""The VAE baseline's networks (as Bohez et al. 2022 and Luo et al. 2024 embed motions; the paper's Sec. on skill
combination): an encoder q(z | proprio, action) of the experts' actions and a decoder p(action | z, proprio).

The decoder (`LatentDecoder`, with the proprioception's normalizer) is the frozen low level a latent policy drives;
the encoder gives the pre-training's label, the latent of each env's terrain expert's action (`LatentLabels`).
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.modules import MLP, EmpiricalNormalization

from stages.teacher import MultiExpertTeacher

STATE_GROUP = "proprio"  # the robot state both halves read (joint positions and velocities, last action, base)
NUM_ACTIONS = 12


class LatentDecoder(nn.Module):
    """(z, proprio) -> joint actions."""

    def __init__(self, obs: TensorDict | None = None, latent_dim: int = 16, state_dim: int | None = None,
                 hidden_dims: tuple[int, ...] | list[int] = (256, 128), activation: str = "elu") -> None:
        super().__init__()
        state_dim = int(state_dim if state_dim is not None else obs[STATE_GROUP].shape[-1])
        self.normalizer = EmpiricalNormalization(state_dim)
        self.decoder = MLP(latent_dim + state_dim, NUM_ACTIONS, list(hidden_dims), activation)
        self.input_dim = int(latent_dim)
        self.obs_groups = [STATE_GROUP]

    def forward(self, obs: dict[str, torch.Tensor] | TensorDict, z: torch.Tensor) -> torch.Tensor:
        return self.decoder(torch.cat([z, self.normalizer(obs[STATE_GROUP])], dim=-1))


class MotionVAE(nn.Module):
    def __init__(self, state_dim: int, latent_dim: int = 16, hidden_dims: tuple[int, ...] | list[int] = (256, 128),
                 activation: str = "elu") -> None:
        super().__init__()
        self.latent_dim = int(latent_dim)
        self.encoder = MLP(state_dim + NUM_ACTIONS, 2 * latent_dim, list(hidden_dims), activation)
        self.low = LatentDecoder(latent_dim=latent_dim, state_dim=state_dim, hidden_dims=hidden_dims,
                                 activation=activation)

    def encode(self, proprio: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and log-variance of q(z | proprio, action)."""
        mu, log_var = self.encoder(torch.cat([self.low.normalizer(proprio), actions], dim=-1)).chunk(2, dim=-1)
        return mu, log_var.clamp(-10.0, 5.0)

    def loss(self, proprio: torch.Tensor, actions: torch.Tensor, kl_coef: float,
             generator: torch.Generator | None = None) -> tuple[torch.Tensor, dict[str, float]]:
        mu, log_var = self.encode(proprio, actions)
        eps = torch.randn(mu.shape, generator=generator, dtype=mu.dtype)
        z = mu + eps * (0.5 * log_var).exp()
        recon = (self.low({STATE_GROUP: proprio}, z) - actions).square().mean()
        kl = 0.5 * (mu.square() + log_var.exp() - 1.0 - log_var).sum(-1).mean()
        return recon + kl_coef * kl, {"reconstruction": recon.item(), "kl": kl.item()}


class LatentLabels(MultiExpertTeacher):
    """Pre-training labels: the encoder's mean latent of each env's terrain expert's action."""

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 vae: dict[str, Any], **kwargs: Any) -> None:
        super().__init__(obs, obs_groups, obs_set, NUM_ACTIONS, **kwargs)
        self.vae = MotionVAE(int(obs[STATE_GROUP].shape[-1]), **vae)
        if self.vae.latent_dim != output_dim:
            raise ValueError(f"vae: the latent policy outputs {output_dim} values, the VAE's latent has "
                             f"{self.vae.latent_dim}")

    def forward(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: Any = None,
                stochastic_output: bool = False) -> torch.Tensor:
        return self.vae.encode(obs[STATE_GROUP], super().forward(obs))[0]
