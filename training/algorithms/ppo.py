"""rsl_rl's PPO with a cheaper mirror loss: one actor pass per mini-batch instead of two.

With data augmentation on, rsl_rl's PPO runs the actor on the mini-batch and its mirror (the surrogate needs the
log-probabilities of both), and then its Symmetry extension runs the actor again on the same doubled batch to get
the action means of the mirror loss. Those means are the ones the first pass just gave its Gaussian
(``output_distribution_params[0]``: the same parameters, the same observations), so MirrorPPO's extension reads them
from there. The loss and its gradient are rsl_rl's (tests/training/algorithms/test_mirror_augmentation.py compares
both), and an update costs one forward and one backward pass of the actor on the doubled batch fewer: on the cpu
preset's 1024-world teacher, with the mirror loss on, the update took 3.0 s of a 4.8 s iteration.
Without augmentation (the mirror loss alone, or logging) rsl_rl's own computation is used.
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.extensions import Symmetry
from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage


class SharedForwardSymmetry(Symmetry):
    """rsl_rl's Symmetry whose mirror loss takes the action means from PPO's forward pass on the augmented batch."""

    def compute_loss(self, actor: MLPModel, batch: RolloutStorage.Batch, original_batch_size: int) -> torch.Tensor:
        if not self.use_data_augmentation:
            return super().compute_loss(actor, batch, original_batch_size)
        mean_actions = actor.output_distribution_params[0]
        if mean_actions.shape[0] != batch.observations.batch_size[0]:
            raise RuntimeError(
                f"the actor's last forward pass was on {mean_actions.shape[0]} samples, not on this augmented "
                f"mini-batch's {batch.observations.batch_size[0]}"
            )
        _, mirrored_mean_actions = self.data_augmentation_func(
            env=self.env, obs=None, actions=mean_actions[:original_batch_size]
        )
        symmetry_loss = torch.nn.functional.mse_loss(
            mean_actions[original_batch_size:], mirrored_mean_actions.detach()[original_batch_size:]
        )
        return symmetry_loss if self.use_mirror_loss else symmetry_loss.detach()


class MirrorPPO(PPO):
    """rsl_rl's PPO whose symmetry extension (``symmetry_cfg``) is SharedForwardSymmetry."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.symmetry is not None:
            extension = self.symmetry
            self.symmetry = SharedForwardSymmetry(
                env=extension.env,
                data_augmentation_func=extension.data_augmentation_func,
                use_data_augmentation=extension.use_data_augmentation,
                use_mirror_loss=extension.use_mirror_loss,
                mirror_loss_coeff=extension.mirror_loss_coeff,
            )
