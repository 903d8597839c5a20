"""Deliberately broken history policies (fixtures, not tests), to prove that the behaviour tests in MuJoCo and in
Drake fail when the robot misbehaves.

Each wraps a working policy (H_t -> action) and breaks it in one way, counting its calls as policy steps
(one call per step of all worlds, as the MuJoCo evaluation and the Drake controller both call it):

- ``LateCollapse``: walks, then from ``collapse_after_s`` folds every leg (the trunk drops to the ground);
- ``Crouch``: walks with every knee bent further (a low trunk, still moving);
- ``Turn``: walks, but reads a yaw-rate command of ``yaw_rate`` instead of the one given (it turns);
- ``Slow``: walks, but reads a forward command of ``forward_velocity`` instead of the one given (as the
  generation-1 policies walk at 0.6 m/s on damped joints);
- a policy that stands still needs no wrapper: ``load_policy("default_pose")``.
"""

from __future__ import annotations

import torch

from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SCALES, OBSERVATION_SLICES


class LateCollapse(torch.nn.Module):
    def __init__(self, policy: torch.nn.Module, collapse_after_s: float):
        super().__init__()
        self.policy = policy
        self.collapse_step = int(round(collapse_after_s / constants.POLICY_TIME_STEP))
        self.calls = 0

    def forward(self, observation_history: torch.Tensor) -> torch.Tensor:
        self.calls += 1
        action = self.policy(observation_history)
        if self.calls <= self.collapse_step:
            return action
        # Thighs forward and calves folded far past their range: the legs give way under the trunk.
        folded = torch.zeros_like(action)
        folded[:, 1::3] = 6.0
        folded[:, 2::3] = 12.0
        return folded


class Crouch(torch.nn.Module):
    def __init__(self, policy: torch.nn.Module, knee_bend_rad: float = 0.6):
        super().__init__()
        self.policy = policy
        # action = (q* - q_default) / 0.25 per joint: a further knee bend of knee_bend_rad, thighs half as much.
        self.offset = torch.zeros(constants.NUM_JOINTS)
        self.offset[1::3] = 0.5 * knee_bend_rad / 0.25
        self.offset[2::3] = -knee_bend_rad / 0.25

    def forward(self, observation_history: torch.Tensor) -> torch.Tensor:
        return self.policy(observation_history) + self.offset


class _ReadsAnotherCommand(torch.nn.Module):
    """Walks, but reads `value` (m/s or rad/s) as command entry `entry` (0 vx, 1 vy, 2 wz) in every history step."""

    def __init__(self, policy: torch.nn.Module, entry: int, value: float):
        super().__init__()
        self.policy = policy
        self.index = OBSERVATION_SLICES["command"].start + entry
        self.scaled_value = float(value * OBSERVATION_SCALES[self.index])

    def forward(self, observation_history: torch.Tensor) -> torch.Tensor:
        history = observation_history.clone()
        history[..., self.index] = self.scaled_value
        return self.policy(history)


class Turn(_ReadsAnotherCommand):
    def __init__(self, policy: torch.nn.Module, yaw_rate: float = 0.8):
        super().__init__(policy, entry=2, value=yaw_rate)


class Slow(_ReadsAnotherCommand):
    def __init__(self, policy: torch.nn.Module, forward_velocity: float = 0.6):
        super().__init__(policy, entry=0, value=forward_velocity)
