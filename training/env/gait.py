"""Gait bookkeeping of the training env: foot contacts, air time and a running duty factor per foot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paloco_drake.arrays import device, namespace
from paloco_drake.models.go1 import constants

FOOT_DUTY_AVERAGE_AT_RESET = 0.5
"""A trot's duty factor: a world starts with no penalty history for either extreme."""


@dataclass(frozen=True)
class GaitStep:
    """One policy step's contact events, (N, 4) per foot."""

    foot_contact: np.ndarray
    """Whether the foot's contact force exceeds the threshold."""
    first_contact: np.ndarray
    """A touch-down: the foot was in the air and is (or was on the last step) in contact."""
    air_time_at_touchdown: np.ndarray
    """s; the air time that ends with this touch-down (0 elsewhere)."""


class GaitTracker:
    """Air time, last contact and an exponential running duty factor of each foot of N worlds."""

    def __init__(
        self,
        num_worlds: int,
        policy_time_step: float,
        contact_force_threshold: float,
        duty_time_constant: float,
        like: np.ndarray | None = None,
    ):
        """like: an array of the kind (numpy, or torch on a device) and float precision to keep the state in."""
        self._dt = policy_time_step
        self._contact_force_threshold = contact_force_threshold
        self._duty_rate = min(policy_time_step / duty_time_constant, 1.0)
        like = np.zeros(0) if like is None else like
        xp = namespace(like)
        shape = (num_worlds, constants.NUM_LEGS)
        self.feet_air_time = xp.zeros(shape, dtype=like.dtype, device=device(like))
        self.foot_duty_average = xp.full(shape, FOOT_DUTY_AVERAGE_AT_RESET, dtype=like.dtype, device=device(like))
        self.last_foot_contact = xp.zeros(shape, dtype=xp.bool, device=device(like))

    def update(self, foot_force_W: np.ndarray) -> GaitStep:
        """Advances by one policy step given the (N, 4, 3) contact forces on the feet."""
        xp = namespace(foot_force_W)
        foot_contact = xp.linalg.vector_norm(foot_force_W, axis=-1) > self._contact_force_threshold
        # A touch-down is judged on this or the last step's contact: a foot can bounce for one step.
        contact_filtered = foot_contact | self.last_foot_contact
        first_contact = (self.feet_air_time > 0.0) & contact_filtered
        self.feet_air_time += self._dt
        air_time_at_touchdown = self.feet_air_time * first_contact
        self.feet_air_time *= ~contact_filtered
        self.last_foot_contact = foot_contact
        loaded = xp.astype(foot_contact, self.foot_duty_average.dtype)
        self.foot_duty_average += self._duty_rate * (loaded - self.foot_duty_average)
        return GaitStep(foot_contact, first_contact, air_time_at_touchdown)

    def reset(self, ids: np.ndarray) -> None:
        self.feet_air_time[ids] = 0.0
        self.foot_duty_average[ids] = FOOT_DUTY_AVERAGE_AT_RESET
        self.last_foot_contact[ids] = False
