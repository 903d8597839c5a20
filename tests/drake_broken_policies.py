"""Deliberately broken policies for the Drake behaviour tests (fixtures, not tests): each wraps a shipped one."""

import torch

from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SCALES, OBSERVATION_SLICES


class CollapseLate(torch.nn.Module):
    """A broken policy: the shipped one until `after` s, then it folds its legs (a late collapse)."""

    def __init__(self, module: torch.nn.Module, after: float):
        super().__init__()
        self.module, self.after_steps, self.calls = module, int(after / constants.POLICY_TIME_STEP), 0
        crouch = torch.zeros(1, constants.NUM_JOINTS)
        crouch[:, 1::3], crouch[:, 2::3] = 3.0, -6.0  # thighs forward, calves folded
        self.crouch = crouch

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        self.calls += 1
        return self.crouch if self.calls > self.after_steps else self.module(history)


class Turning(torch.nn.Module):
    """A broken policy: the shipped one, seeing a yaw-rate command of 0.6 rad/s it was never given."""

    def __init__(self, module: torch.nn.Module):
        super().__init__()
        self.module = module

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        history = history.clone()
        wz = OBSERVATION_SLICES["command"].start + 2
        history[..., wz] = 0.6 * float(OBSERVATION_SCALES[wz])
        return self.module(history)
