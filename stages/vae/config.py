"""VAE baseline config (torch-free): the motion VAE's training, then the latent policy (`HighLevelConfig`)."""

from __future__ import annotations

from pydantic import Field

from sim.config import FrozenModel
from stages.skills.config import HighLevelConfig
from stages.limits import ITERATIONS_BOUND, MAX_ITERATIONS


class MotionVAESettings(FrozenModel):
    """The encoder q(z | proprio, action) and decoder p(action | z, proprio), trained on the experts' roll-outs."""

    latent_dim: int = Field(16, ge=1)
    hidden_dims: tuple[int, ...] = (256, 128)
    iterations: int = Field(100, ge=1, le=MAX_ITERATIONS, description="collect-and-update rounds on the experts' "
                            "roll-outs; " + ITERATIONS_BOUND)
    num_steps_per_env: int = Field(24, ge=1)
    updates_per_iteration: int = Field(20, ge=1)
    batch_size: int = Field(1024, ge=1)
    buffer_iterations: int = Field(20, ge=1, description="rounds of roll-outs kept for the updates")
    learning_rate: float = Field(1e-3, gt=0)
    kl_coef: float = Field(1e-3, ge=0, description="beta: weight of KL(q || N(0, I)) beside the action error")
    # the experts act with this noise (their clean action is the target), so the data covers states beside their path
    action_noise_std: float = Field(0.2, ge=0)


class VAEConfig(HighLevelConfig):
    """Skills embedded in a latent space (Bohez et al. 2022, Luo et al. 2024): a policy drives the frozen decoder."""

    OUTPUT = "vae"

    vae: MotionVAESettings = Field(default_factory=MotionVAESettings)
