"""The heading hold's rule, defined once for Drake's ``HeadingHold`` system, the MuJoCo env's heading-holding
commands (``training.env.config.CommandConfig.heading_hold_probability``) and the evaluation scripts: legged_gym's
heading command, a yaw-rate command that steers the trunk's heading back to a target,
wz = clip(gain wrap(target - yaw), +-max_yaw_rate).

numpy arrays, torch tensors or plain floats (paloco_drake.arrays): a result is of its inputs' kind; floats give a
float.
"""

from __future__ import annotations

import math
from typing import Any

from paloco_drake.arrays import as_float, namespace
from paloco_drake.observation import TRAINED_COMMAND_LIMITS

HEADING_HOLD_GAIN = 0.5
"""1/s; legged_gym's heading command (wz = 0.5 wrap(heading - yaw), clipped to the command range)."""
MAX_YAW_RATE_COMMAND = TRAINED_COMMAND_LIMITS[2]
"""rad/s; the training command range's bound on wz."""


def wrap_angle(angle: Any) -> Any:
    """rad; angle wrapped to [-pi, pi]: angle - 2 pi n with n the nearest integer (ties to even), which is
    math.remainder(angle, 2 pi) to the bit for |angle| < 4 pi (the subtraction is exact there)."""
    xp = namespace(angle)
    angle = as_float(angle, xp)
    return angle - 2.0 * math.pi * xp.round(angle / (2.0 * math.pi))


def heading_hold_yaw_rate(
    target_heading: Any, yaw: Any, gain: float = HEADING_HOLD_GAIN, max_yaw_rate: float = MAX_YAW_RATE_COMMAND
) -> Any:
    """rad/s; gain times the heading error (target_heading - yaw, rad, wrapped to [-pi, pi]), clipped to
    +-max_yaw_rate."""
    xp = namespace(target_heading, yaw)
    error = wrap_angle(as_float(target_heading, xp, like=yaw) - as_float(yaw, xp, like=target_heading))
    rate = xp.clip(gain * error, -max_yaw_rate, max_yaw_rate)
    if isinstance(target_heading, float | int) and isinstance(yaw, float | int):
        return float(rate)
    return rate
