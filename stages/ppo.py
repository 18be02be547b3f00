"""rsl_rl 5.5's PPO without a redundant actor pass, the algorithm class every PPO stage builds.

With symmetry augmentation on, rsl_rl's `Symmetry.compute_loss` runs the actor once more over the augmented
mini-batch, only to log the mirror loss (or to add it, with `use_mirror_loss`). The action means it needs are the
ones the PPO loss computed an instant earlier from the same parameters and observations (a Gaussian's mean is the
MLP output, `GaussianDistribution.deterministic_output`), so `ReusedMeansSymmetry` reads them from the actor's
distribution instead: the same loss, one actor forward and backward less per mini-batch.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from rsl_rl.algorithms import PPO
from rsl_rl.extensions.symmetry import Symmetry


class ReusedMeansSymmetry(Symmetry):
    def compute_loss(self, actor, batch, original_batch_size: int) -> torch.Tensor:
        if not self.use_data_augmentation:  # the batch was not augmented: the means on mirrored obs are not there
            return super().compute_loss(actor, batch, original_batch_size)
        means = actor.output_distribution_params[0]  # (original + mirrored) x actions, from PPO's forward
        with torch.set_grad_enabled(self.use_mirror_loss and torch.is_grad_enabled()):
            _, mirrored = self.data_augmentation_func(env=self.env, obs=None, actions=means[:original_batch_size])
            loss = nn.functional.mse_loss(means[original_batch_size:], mirrored.detach()[original_batch_size:])
        return loss if self.use_mirror_loss else loss.detach()


class ExpertPPO(PPO):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.symmetry is not None:
            s = self.symmetry
            self.symmetry = ReusedMeansSymmetry(s.env, s.data_augmentation_func, s.use_data_augmentation,
                                                s.use_mirror_loss, s.mirror_loss_coeff)
