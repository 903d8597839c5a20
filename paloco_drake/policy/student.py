"""The deployable PA-LOCO policies (torch only): observation history in, action out.

``StudentPolicy``: l = E^H(H_t), a = pi^S(o_t, l), with o_t the newest row of H_t.
``ResidualPolicy``: the frozen student plus the residual R(o_t, l); it returns the
equivalent action a_s + (RESIDUAL_ACTION_SCALE / ACTION_SCALE) a_r, so that the
library's ``joint_targets_from_action`` gives q* = q_default + s (0.25 a_s + 0.1 a_r)
and the Drake ``TorchPolicy`` runs both kinds unchanged.

Both return their action clipped to +-``action_clip``, the clip of the env they were trained in
(``paloco_drake.action``; a policy file without one was trained at ``DEFAULT_ACTION_CLIP``).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from paloco_drake.action import ACTION_SCALE, DEFAULT_ACTION_CLIP, RESIDUAL_ACTION_SCALE, validated_action_clip
from paloco_drake.models.go1.constants import NUM_JOINTS
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.policy.networks import mlp


class StudentPolicy(torch.nn.Module):
    """E^H on the flattened history, then pi^S on (o_t, l)."""

    def __init__(
        self,
        latent_dim: int = 22,
        history_hidden: Sequence[int] = (1024, 512, 256),
        actor_hidden: Sequence[int] = (512, 256, 128),
        history_length: int = HISTORY_LENGTH,
        activation: str = "elu",
        action_clip: float = DEFAULT_ACTION_CLIP,
    ):
        super().__init__()
        self.action_clip = validated_action_clip(action_clip)
        self.history_length = int(history_length)
        self.latent_dim = int(latent_dim)
        self.history_hidden = tuple(int(width) for width in history_hidden)
        self.actor_hidden = tuple(int(width) for width in actor_hidden)
        self.activation = activation
        self.history_encoder = mlp(self.history_length * OBSERVATION_SIZE, history_hidden, latent_dim, activation)
        self.actor = mlp(OBSERVATION_SIZE + latent_dim, actor_hidden, NUM_JOINTS, activation)

    def policy_kwargs(self) -> dict:
        """Plain keyword arguments that rebuild this module (what a policy file stores)."""
        return {
            "latent_dim": self.latent_dim,
            "history_hidden": list(self.history_hidden),
            "actor_hidden": list(self.actor_hidden),
            "history_length": self.history_length,
            "activation": self.activation,
            "action_clip": self.action_clip,
        }

    def latent(self, observation_history: torch.Tensor) -> torch.Tensor:
        """l_t (B, latent_dim) from H_t (B, history_length, 45)."""
        return self.history_encoder(observation_history.reshape(observation_history.shape[0], -1))

    def act(self, observation_history: torch.Tensor, latent: torch.Tensor) -> torch.Tensor:
        return self.actor(torch.cat([observation_history[:, -1, :], latent], dim=-1))

    def forward(self, observation_history: torch.Tensor) -> torch.Tensor:
        action = self.act(observation_history, self.latent(observation_history))
        return action.clamp(-self.action_clip, self.action_clip)


class ResidualPolicy(torch.nn.Module):
    """The student with the residual network R(o_t, l_t) on top.

    student: the module, or its ``policy_kwargs()`` (how a policy file rebuilds it from plain values).
    """

    def __init__(
        self,
        student: StudentPolicy | dict,
        residual_hidden: Sequence[int] = (256, 128, 64),
        activation: str = "elu",
        action_clip: float = DEFAULT_ACTION_CLIP,
    ):
        super().__init__()
        self.action_clip = validated_action_clip(action_clip)
        """Clips the combined action (the student's own clip is not applied inside)."""
        self.student = StudentPolicy(**student) if isinstance(student, dict) else student
        self.residual_hidden = tuple(int(width) for width in residual_hidden)
        self.activation = activation
        self.residual = mlp(OBSERVATION_SIZE + self.student.latent_dim, residual_hidden, NUM_JOINTS, activation)
        self.residual_weight = RESIDUAL_ACTION_SCALE / ACTION_SCALE

    def policy_kwargs(self) -> dict:
        return {
            "student": self.student.policy_kwargs(),
            "residual_hidden": list(self.residual_hidden),
            "activation": self.activation,
            "action_clip": self.action_clip,
        }

    def residual_action(self, observation_history: torch.Tensor, latent: torch.Tensor) -> torch.Tensor:
        return self.residual(torch.cat([observation_history[:, -1, :], latent], dim=-1))

    def forward(self, observation_history: torch.Tensor) -> torch.Tensor:
        latent = self.student.latent(observation_history)
        student_action = self.student.act(observation_history, latent)
        action = student_action + self.residual_weight * self.residual_action(observation_history, latent)
        return action.clamp(-self.action_clip, self.action_clip)
