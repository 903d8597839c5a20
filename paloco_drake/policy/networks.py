"""Small building blocks shared by the PA-LOCO networks (torch only)."""

from __future__ import annotations

from collections.abc import Sequence

import torch

ACTIVATIONS: dict[str, type[torch.nn.Module]] = {"elu": torch.nn.ELU, "relu": torch.nn.ReLU, "tanh": torch.nn.Tanh}


def mlp(input_dim: int, hidden_dims: Sequence[int], output_dim: int, activation: str = "elu") -> torch.nn.Sequential:
    """Linear layers with `activation` between them and a linear output (ELU everywhere in the paper)."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation {activation!r}; choose one of {sorted(ACTIVATIONS)}")
    layers: list[torch.nn.Module] = []
    width = int(input_dim)
    for hidden in hidden_dims:
        layers += [torch.nn.Linear(width, int(hidden)), ACTIVATIONS[activation]()]
        width = int(hidden)
    layers.append(torch.nn.Linear(width, int(output_dim)))
    return torch.nn.Sequential(*layers)
