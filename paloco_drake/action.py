"""The action mapping: policy actions to PD joint targets, defined once for MuJoCo and Drake.

q* = q_default + ACTION_SCALE * s * a, where s is HIP_ACTION_FACTOR on the hip abduction
joints and 1 elsewhere (the authors' code); with the residual policy,
q* = q_default + s * (ACTION_SCALE * a_student + RESIDUAL_ACTION_SCALE * a_residual).

The action is clipped to +-clip before it is mapped and before it becomes the next o_t's last action
(the authors' code clips at 100). The clip a policy was trained with travels in its policy file (the
modules' ``action_clip``), so that the MuJoCo env and the Drake systems clip alike.

clip_action and joint_targets_from_action take numpy arrays or torch tensors (paloco_drake.arrays, the training
env's torch path); combined_action and pd_torque are numpy (the Drake systems').
"""

from __future__ import annotations

import numpy as np

from paloco_drake.arrays import as_float, constant, namespace
from paloco_drake.models.go1 import constants

ACTION_SCALE = 0.25
RESIDUAL_ACTION_SCALE = 0.1
HIP_ACTION_FACTOR = 0.5
DEFAULT_ACTION_CLIP = 100.0
"""The authors' clip; the clip of every policy file that does not name its own."""

JOINT_ACTION_FACTORS = np.array(
    [HIP_ACTION_FACTOR if kind == "hip" else 1.0 for _ in constants.LEG_NAMES for kind in constants.JOINT_KINDS]
)
"""Per-joint factor s on top of the action scales, joint order."""


def validated_action_clip(clip: float) -> float:
    """`clip` as a float; ValueError naming it unless it is a finite number > 0."""
    value = float(clip)
    if not (np.isfinite(value) and value > 0.0):
        raise ValueError(f"action_clip must be a finite number > 0, got {clip!r}")
    return value


def clip_action(action: np.ndarray, clip: float = DEFAULT_ACTION_CLIP) -> np.ndarray:
    """The action clipped to [-clip, clip] (policy units), batched; what both simulators map and feed back."""
    xp = namespace(action)
    return xp.clip(as_float(action, xp), min=-clip, max=clip)


def joint_targets_from_action(action: np.ndarray, residual_action: np.ndarray | None = None) -> np.ndarray:
    """PD targets q* (rad, joint order) from a policy action (and an optional residual action), batched."""
    xp = namespace(action, residual_action)
    offset = ACTION_SCALE * as_float(action, xp)
    if residual_action is not None:
        offset = offset + RESIDUAL_ACTION_SCALE * as_float(residual_action, xp, offset)
    return constant(constants.DEFAULT_JOINT_ANGLES, offset) + constant(JOINT_ACTION_FACTORS, offset) * offset


def combined_action(action: np.ndarray, residual_action: np.ndarray | None = None) -> np.ndarray:
    """The one action with the same q* as (a_s, a_r): a_s + (RESIDUAL_ACTION_SCALE / ACTION_SCALE) a_r, batched.

    This is the action a residual policy reports (its last action in o_t, as in training).
    """
    action = np.asarray(action, dtype=float)
    if residual_action is None:
        return action.copy()
    return action + (RESIDUAL_ACTION_SCALE / ACTION_SCALE) * np.asarray(residual_action, dtype=float)


def pd_torque(
    q_desired: np.ndarray,
    joint_positions: np.ndarray,
    joint_velocities: np.ndarray,
    kp: float = constants.KP,
    kd: float = constants.KD,
    torque_limits: np.ndarray = constants.TORQUE_LIMITS,
) -> np.ndarray:
    """tau = clip(Kp (q* - q) - Kd v, -tau_max, tau_max) in N m, batched; the PD of both simulators."""
    torque = kp * (np.asarray(q_desired) - np.asarray(joint_positions)) - kd * np.asarray(joint_velocities)
    return np.clip(torque, -torque_limits, torque_limits)
