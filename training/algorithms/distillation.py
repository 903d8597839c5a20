"""Latent distillation: rsl_rl's Distillation with the paper's loss on actions and latents.

L = MSE(a_teacher, a_student) + latent_loss_weight * MSE(l_teacher, l_student), with
trajectories rolled out by the student (rsl_rl's Distillation already acts with the
student) and the learning rate lr0 * decay^(updates / decay_every) of the authors' code.

With ``mirror_augmentation`` (not in the paper) every mini-batch is doubled by its left-right mirror, labelled with
the mirror of the teacher's actions and the teacher's latent of the mirrored privileged observations
(training.algorithms.symmetry), so the student learns the same gait on both sides of its body. Without it a student
of a near-symmetric teacher stepped sideways: generation 6's, +0.029 m/s on flat ground under a zero vy command and
+0.066 on stairs in MuJoCo, against the teacher's +0.002 and +0.005
(experiments/shipped_policies_fine_tune_chain/generation6.md). The update also logs ``mirror``, MSE(pi(mirror o),
mirror pi(o)) of the student's actions, with or without the augmentation.
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import Distillation

from paloco_drake import symmetry
from training.algorithms.symmetry import mirror_augmentation as mirror_batch

MIRROR_ERROR_SAMPLES = 256
"""Samples of a mini-batch the logged mirror error is measured on when the batch is not augmented."""


def latent_distillation_loss(
    student_actions: torch.Tensor,
    teacher_actions: torch.Tensor,
    student_latents: torch.Tensor,
    teacher_latents: torch.Tensor,
    latent_loss_weight: float = 1.0,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(total, action term, latent term); each term is a mean over batch and components."""
    action_loss = torch.nn.functional.mse_loss(student_actions, teacher_actions)
    latent_loss = torch.nn.functional.mse_loss(student_latents, teacher_latents)
    return action_loss + latent_loss_weight * latent_loss, action_loss, latent_loss


class LatentDistillation(Distillation):
    """Distillation whose student also imitates the teacher's privileged latent (non-recurrent models)."""

    def __init__(
        self,
        *args,
        latent_loss_weight: float = 1.0,
        learning_rate_decay: float = 0.995,
        learning_rate_decay_every: int = 10,
        mirror_augmentation: bool = False,
        **kwargs,
    ) -> None:
        super().__init__(*args, **kwargs)
        self.mirror_augmentation = bool(mirror_augmentation)
        self.latent_loss_weight = float(latent_loss_weight)
        self.learning_rate_decay = float(learning_rate_decay)
        self.learning_rate_decay_every = int(learning_rate_decay_every)
        self.initial_learning_rate = float(self.learning_rate)

    def save(self) -> dict:
        # The schedule's clock travels with the checkpoint, so that a resumed run keeps decaying from where it was.
        return {**super().save(), "num_updates": int(self.num_updates)}

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        load_iteration = super().load(loaded_dict, load_cfg, strict)
        if "num_updates" in loaded_dict:
            self.num_updates = int(loaded_dict["num_updates"])
            self.learning_rate = self.scheduled_learning_rate(self.num_updates)
        return load_iteration

    def scheduled_learning_rate(self, num_updates: int) -> float:
        return self.initial_learning_rate * self.learning_rate_decay ** (num_updates / self.learning_rate_decay_every)

    def update(self) -> dict[str, float]:
        self.num_updates += 1
        self.learning_rate = self.scheduled_learning_rate(self.num_updates)
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate
        totals = {"behavior": 0.0, "latent": 0.0, "total": 0.0, "mirror": 0.0}
        count = 0
        accumulated = None
        for _ in range(self.num_learning_epochs):
            for batch in self.storage.generator():
                observations, teacher_actions = batch.observations, batch.privileged_actions
                batch_size = teacher_actions.shape[0]
                if self.mirror_augmentation:
                    observations, teacher_actions = mirror_batch(obs=observations, actions=teacher_actions)
                with torch.no_grad():
                    teacher_latents = self.teacher.privileged_latent(observations)
                student_actions = self.student(observations)
                student_latents = self.student.history_latent(observations)
                loss, action_loss, latent_loss = latent_distillation_loss(
                    student_actions, teacher_actions, student_latents, teacher_latents, self.latent_loss_weight
                )
                totals["mirror"] += self._mirror_error(observations, student_actions, batch_size)
                accumulated = loss if accumulated is None else accumulated + loss
                totals["behavior"] += action_loss.item()
                totals["latent"] += latent_loss.item()
                totals["total"] += loss.item()
                count += 1
                # As rsl_rl's Distillation: one gradient step per gradient_length time steps of the rollout.
                if count % self.gradient_length == 0:
                    self.optimizer.zero_grad()
                    accumulated.backward()
                    if self.is_multi_gpu:
                        # rsl_rl's own update does this too: every process steps with the mean gradient.
                        self.reduce_parameters()
                    if self.max_grad_norm:
                        torch.nn.utils.clip_grad_norm_(self.student.parameters(), self.max_grad_norm)
                    self.optimizer.step()
                    accumulated = None
        self.storage.clear()
        return {name: value / max(count, 1) for name, value in totals.items()}

    @torch.no_grad()
    def _mirror_error(self, observations, student_actions: torch.Tensor, batch_size: int) -> float:
        """MSE(pi(mirror o), mirror pi(o)) over the mini-batch; an augmented batch already holds pi(mirror o), else
        the first MIRROR_ERROR_SAMPLES of it are mirrored and run (a logged figure should not cost a second pass)."""
        if self.mirror_augmentation:
            actions, mirrored = student_actions[:batch_size], student_actions[batch_size:]
        else:
            count = min(batch_size, MIRROR_ERROR_SAMPLES)
            actions = student_actions[:count]
            mirrored = self.student(mirror_batch(obs=observations[:count])[0][count:])
        return torch.nn.functional.mse_loss(mirrored, symmetry.ACTION(actions.detach())).item()
