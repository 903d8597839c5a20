"""A plain MLP on the most recent observations of H_t: the simplest deployable history policy."""

from __future__ import annotations

import torch

from paloco_drake.models.go1.constants import NUM_JOINTS
from paloco_drake.observation import OBSERVATION_SIZE


class HistoryMlpPolicy(torch.nn.Module):
    """a = MLP(last `num_observations` rows of H_t, flattened), ELU hidden layers."""

    def __init__(self, num_observations: int = 1, hidden_dims: tuple[int, ...] = (256, 128, 64)):
        super().__init__()
        self.num_observations = int(num_observations)
        layers: list[torch.nn.Module] = []
        width = self.num_observations * OBSERVATION_SIZE
        for hidden in hidden_dims:
            layers += [torch.nn.Linear(width, int(hidden)), torch.nn.ELU()]
            width = int(hidden)
        layers.append(torch.nn.Linear(width, NUM_JOINTS))
        self.mlp = torch.nn.Sequential(*layers)

    def forward(self, observation_history: torch.Tensor) -> torch.Tensor:
        recent = observation_history[:, -self.num_observations :, :]
        return self.mlp(recent.reshape(recent.shape[0], -1))
