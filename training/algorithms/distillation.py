"""Latent distillation: rsl_rl's Distillation with the paper's loss on actions and latents.

L = MSE(a_teacher, a_student) + latent_loss_weight * MSE(l_teacher, l_student), with
trajectories rolled out by the student (rsl_rl's Distillation already acts with the
student) and the learning rate lr0 * decay^(updates / decay_every) of the authors' code.
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import Distillation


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
        **kwargs,
    ) -> None:
        super().__init__(*args, **kwargs)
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
        totals = {"behavior": 0.0, "latent": 0.0, "total": 0.0}
        count = 0
        accumulated = None
        for _ in range(self.num_learning_epochs):
            for batch in self.storage.generator():
                observations = batch.observations
                with torch.no_grad():
                    teacher_latents = self.teacher.privileged_latent(observations)
                student_actions = self.student(observations)
                student_latents = self.student.history_latent(observations)
                loss, action_loss, latent_loss = latent_distillation_loss(
                    student_actions, batch.privileged_actions, student_latents, teacher_latents, self.latent_loss_weight
                )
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
