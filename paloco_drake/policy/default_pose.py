"""The controller used until trained policies ship: hold the default pose."""

from __future__ import annotations

import torch

from paloco_drake.models.go1.constants import NUM_JOINTS


class DefaultPosePolicy(torch.nn.Module):
    """Action zero for every history, i.e. q* = q_default."""

    def forward(self, observation_history: torch.Tensor) -> torch.Tensor:
        return observation_history.new_zeros(observation_history.shape[0], NUM_JOINTS)
