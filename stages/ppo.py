"""rsl_rl 6.1's PPO without a redundant actor pass, the algorithm class every PPO stage builds.

With symmetry augmentation on, rsl_rl's `Symmetry.compute_loss` runs the actor once more over the augmented
mini-batch, only to log the mirror loss (or to add it, with `use_mirror_loss`). The action means it needs are the
ones the PPO loss computed an instant earlier from the same parameters and observations (a Gaussian's mean is the
MLP output, `GaussianDistribution.deterministic_output`), so `ReusedMeansSymmetry` reads them from the actor's
distribution instead: the same loss, one actor forward and backward less per mini-batch.

`symmetry_fraction` (<= 0.5) mirrors only that share of each mini-batch: the update then sees `fraction` of the
originals plus their mirror images, so at 0.5 it costs what an update without symmetry costs (the augmentation
doubles every matmul of the update, which is ~80 % of its time). The share is a window that moves on each epoch, so
every sample is used as often (rsl_rl draws one permutation for all epochs).

`critic_learning_rate` gives the critic its own Adam at a fixed rate (`CriticApartAdam`): rsl_rl steps actor and
critic with one optimizer, so a KL-adaptive schedule that must take the student's steps down to 1e-5 takes a fresh
critic's with them. `anchor_pull` draws the actor back towards the weights it started from after every optimizer
step (decoupled, as AdamW's decay, but towards the start instead of 0: L2-SP, Li et al. 2018), which bounds a random
walk of noisy steps. Neither stopped the student's collapse in laptop-scale fine-tuning.
"""

from __future__ import annotations

from typing import Callable

import torch
import torch.nn as nn

from rsl_rl.algorithms import PPO
from rsl_rl.extensions.symmetry import Symmetry


class ReusedMeansSymmetry(Symmetry):
    def __init__(self, *args, fraction: float = 1.0, num_mini_batches: int = 1, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not (fraction == 1.0 or 0.0 < fraction <= 0.5):
            raise ValueError(f"symmetry_fraction must be 1 or in (0, 0.5], got {fraction}")
        self.fraction, self.num_mini_batches = fraction, num_mini_batches
        self._calls = 0
        self._originals: int | None = None  # originals in the augmented batch, when fewer than the mini-batch's

    def augment_batch(self, batch, original_batch_size: int) -> None:
        self._originals = None
        k = int(self.fraction * original_batch_size)  # 2k <= the mini-batch: PPO slices that many rows
        if self.fraction == 1.0 or not self.use_data_augmentation or k == 0:
            return super().augment_batch(batch, original_batch_size)
        start = (self._calls // self.num_mini_batches) * k  # the window moves once per epoch
        self._calls += 1
        idx = (torch.arange(k, device=batch.actions.device) + start) % original_batch_size
        for name in ("observations", "actions", "values", "advantages", "returns", "old_actions_log_prob"):
            setattr(batch, name, getattr(batch, name)[idx])
        mean, std = (p[idx] for p in batch.old_distribution_params)
        super().augment_batch(batch, k)
        # PPO slices the first `original_batch_size` (>= 2k) rows for its KL: the mirrored rows need old parameters
        # too, under the augmentation's own assumption (the old policy was symmetric)
        _, mirrored_mean = self.data_augmentation_func(env=self.env, obs=None, actions=mean)
        _, mirrored_std = self.data_augmentation_func(env=self.env, obs=None, actions=std)
        batch.old_distribution_params = (mirrored_mean, mirrored_std.abs())
        self._originals = k

    def originals_kl(self, kl: Callable[..., torch.Tensor]) -> Callable[..., torch.Tensor]:
        """`kl` over the originals of a fractionally augmented mini-batch alone, as rsl_rl's full augmentation reads
        it. PPO's KL-adaptive schedule takes the first `original_batch_size` rows, half of them mirrored under
        `fraction`: while the policy is not yet symmetric their KL is large, and it held the learning rate at
        rsl_rl's floor (1e-5) through whole trainings."""
        def originals(old: tuple[torch.Tensor, ...], new: tuple[torch.Tensor, ...]) -> torch.Tensor:
            k = self._originals
            return kl(old, new) if k is None else kl(tuple(p[:k] for p in old), tuple(p[:k] for p in new))
        return originals

    def compute_loss(self, actor, batch, original_batch_size: int) -> torch.Tensor:
        if not self.use_data_augmentation:  # the batch was not augmented: the means on mirrored obs are not there
            return super().compute_loss(actor, batch, original_batch_size)
        k = self._originals or original_batch_size
        means = actor.output_distribution_params[0]  # (original + mirrored) x actions, from PPO's forward
        with torch.set_grad_enabled(self.use_mirror_loss and torch.is_grad_enabled()):
            _, mirrored = self.data_augmentation_func(env=self.env, obs=None, actions=means[:k])
            loss = nn.functional.mse_loss(means[k:2 * k], mirrored.detach()[k:])
        return loss if self.use_mirror_loss else loss.detach()


class CriticApartAdam:
    """Two Adams behind one optimizer's interface. `param_groups` are the actor's, so rsl_rl's learning-rate
    schedule (which sets every group's lr) moves the actor's steps only; the critic keeps `critic.param_groups`."""

    def __init__(self, actor_params: list, critic_params: list, lr: float, critic_lr: float) -> None:
        self.actor = torch.optim.Adam(actor_params, lr=lr)
        self.critic = torch.optim.Adam(critic_params, lr=critic_lr)

    @property
    def param_groups(self) -> list[dict]:
        return self.actor.param_groups

    def zero_grad(self, set_to_none: bool = True) -> None:
        self.actor.zero_grad(set_to_none)
        self.critic.zero_grad(set_to_none)

    def step(self) -> None:
        self.actor.step()
        self.critic.step()

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critic": self.critic.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        if set(state) != {"actor", "critic"}:
            raise ValueError("optimizer state: a shared actor-critic Adam's, but this run gives the critic its own "
                             "(critic_learning_rate); resume with the setting it was saved with")
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])


class ExpertPPO(PPO):
    def __init__(self, *args, critic_learning_rate: float | None = None, anchor_pull: float = 0.0,
                 symmetry_fraction: float = 1.0, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.anchor_pull = anchor_pull
        self._anchor: list[tuple[torch.Tensor, torch.Tensor]] = []  # (actor parameter, its start value)
        if critic_learning_rate is not None:
            actor = list(self.actor.parameters())
            seen = set(map(id, actor))
            critic = [p for p in self.critic.parameters() if id(p) not in seen]
            self.optimizer = CriticApartAdam(actor, critic, self.learning_rate, critic_learning_rate)
        if anchor_pull:
            getattr(self.optimizer, "actor", self.optimizer).register_step_post_hook(lambda *_: self._pull())
        if self.symmetry is not None:
            s = self.symmetry
            self.symmetry = ReusedMeansSymmetry(s.env, s.data_augmentation_func, s.use_data_augmentation,
                                                s.use_mirror_loss, s.mirror_loss_coeff, fraction=symmetry_fraction,
                                                num_mini_batches=self.num_mini_batches)
            self.actor.get_kl_divergence = self.symmetry.originals_kl(self.actor.get_kl_divergence)

    def set_anchor(self, start: nn.Module) -> None:
        """Pull the actor towards `start`'s weights (a module shaped like the actor; its action std is not pulled)."""
        if not self.anchor_pull:
            return
        ref = dict(start.named_parameters())
        self._anchor = [(p, ref[n].detach().clone()) for n, p in self.actor.named_parameters()
                        if not n.startswith("distribution.")]

    @torch.no_grad()
    def _pull(self) -> None:
        for p, p0 in self._anchor:
            p.lerp_(p0, self.anchor_pull)
