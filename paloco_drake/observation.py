"""The proprioceptive observation o_t: layout, scales and noise, defined once for MuJoCo and Drake.

o_t (45) is, in this order (the paper's and its authors' code):

=================  ====  =====================================================  ==========
term               size  quantity                                               scale
=================  ====  =====================================================  ==========
base_ang_vel       3     w_WB_B, trunk angular velocity in the trunk frame      0.25
projected_gravity  3     unit gravity direction in the trunk frame              1
command            3     (vx, vy, wz) command                                   2, 2, 0.25
joint_pos          12    q - q_default, joint order of the Go1 constants        1
joint_vel          12    joint velocities                                       0.05
last_action        12    the policy's previous action                           1
=================  ====  =====================================================  ==========

Noise is uniform in +-(noise * scale), i.e. the noise amplitudes below are in the
quantity's own units, before scaling (the authors' convention, noise level 1.0).
The history H_t stacks the last ``HISTORY_LENGTH`` o_t, oldest first.

projected_gravity, proprioceptive_observation and add_observation_noise take numpy arrays or torch tensors
(paloco_drake.arrays); the history helpers are numpy (the Drake systems').
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paloco_drake.arrays import as_float, constant, namespace
from paloco_drake.models.go1 import constants
from paloco_drake.rotations import rotate_transposed, rotation_matrix_from_quaternion

GRAVITY_DIRECTION_W = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class ObservationTerm:
    name: str
    size: int
    scale: tuple[float, ...]
    """Multiplies the raw quantity; one value per component."""
    noise: float
    """Half-width of the uniform noise, in the raw quantity's units (before scaling)."""


PROPRIOCEPTIVE_TERMS: tuple[ObservationTerm, ...] = (
    ObservationTerm("base_ang_vel", 3, (0.25,) * 3, noise=0.2),
    ObservationTerm("projected_gravity", 3, (1.0,) * 3, noise=0.05),
    ObservationTerm("command", 3, (2.0, 2.0, 0.25), noise=0.0),
    ObservationTerm("joint_pos", constants.NUM_JOINTS, (1.0,) * constants.NUM_JOINTS, noise=0.01),
    ObservationTerm("joint_vel", constants.NUM_JOINTS, (0.05,) * constants.NUM_JOINTS, noise=1.5),
    ObservationTerm("last_action", constants.NUM_JOINTS, (1.0,) * constants.NUM_JOINTS, noise=0.0),
)


def term_slices(terms: tuple[ObservationTerm, ...]) -> dict[str, slice]:
    """Each term's columns in the vector that lists `terms` in order."""
    slices, start = {}, 0
    for term in terms:
        slices[term.name] = slice(start, start + term.size)
        start += term.size
    return slices


OBSERVATION_SLICES: dict[str, slice] = term_slices(PROPRIOCEPTIVE_TERMS)
OBSERVATION_SIZE = sum(term.size for term in PROPRIOCEPTIVE_TERMS)
TRAINED_COMMAND_LIMITS = (1.0, 1.0, 1.0)
"""|vx| (m/s), |vy| (m/s), |wz| (rad/s) at most: the command ranges the policies are trained on (the paper's;
training.env.config.CommandConfig's defaults are made from these). Entry points of both simulators refuse a
command beyond them."""
OBSERVATION_SCALES = np.concatenate([np.asarray(term.scale) for term in PROPRIOCEPTIVE_TERMS])
OBSERVATION_NOISE = np.concatenate(
    [np.full(term.size, term.noise) * np.asarray(term.scale) for term in PROPRIOCEPTIVE_TERMS]
)
"""Half-width of the uniform noise on each component of the scaled o_t."""

HISTORY_LENGTH = 50
"""Observations in H_t (1 s at 50 Hz)."""
HISTORY_SIZE = HISTORY_LENGTH * OBSERVATION_SIZE

assert OBSERVATION_SIZE == 45


def projected_gravity(quaternion_WB_wxyz: np.ndarray) -> np.ndarray:
    """Unit gravity direction expressed in the trunk frame, (..., 3)."""
    R_WB = rotation_matrix_from_quaternion(quaternion_WB_wxyz)
    return rotate_transposed(R_WB, constant(GRAVITY_DIRECTION_W, R_WB))


def proprioceptive_observation(
    w_WB_B: np.ndarray,
    quaternion_WB_wxyz: np.ndarray,
    command: np.ndarray,
    joint_positions: np.ndarray,
    joint_velocities: np.ndarray,
    last_action: np.ndarray,
    *,
    projected_gravity_B: np.ndarray | None = None,
) -> np.ndarray:
    """The scaled, noise-free o_t (..., 45) from raw quantities, batched over leading axes.

    Args:
        w_WB_B: trunk angular velocity in the world, expressed in the trunk frame (rad/s).
        quaternion_WB_wxyz: trunk orientation in the world.
        command: (vx m/s, vy m/s, wz rad/s).
        joint_positions: rad, joint order.
        joint_velocities: rad/s, joint order.
        last_action: the previous policy action (policy units).
        projected_gravity_B: projected_gravity(quaternion_WB_wxyz), if the caller has it already (a caller that
            rotates w_WB_W into the trunk frame can rotate gravity with the same rotation matrix).
    """
    xp = namespace(w_WB_B, quaternion_WB_wxyz, command, joint_positions, joint_velocities, last_action)
    if projected_gravity_B is None:
        projected_gravity_B = projected_gravity(quaternion_WB_wxyz)
    like = as_float(joint_positions, xp)
    raw = xp.concat(
        [
            as_float(w_WB_B, xp, like),
            as_float(projected_gravity_B, xp, like),
            as_float(command, xp, like),
            like - constant(constants.DEFAULT_JOINT_ANGLES, like),
            as_float(joint_velocities, xp, like),
            as_float(last_action, xp, like),
        ],
        axis=-1,
    )
    return raw * constant(OBSERVATION_SCALES, like)


def add_observation_noise(observation: np.ndarray, rng: np.random.Generator, noise_level: float = 1.0) -> np.ndarray:
    """o_t plus uniform noise of half-width noise_level * OBSERVATION_NOISE per component; rng draws arrays of
    observation's kind (a numpy Generator, or paloco_drake.arrays.TorchRandom for tensors)."""
    half_width = noise_level * constant(OBSERVATION_NOISE, observation)
    return observation + rng.uniform(-1.0, 1.0, size=tuple(observation.shape)) * half_width


def initial_history(observation: np.ndarray) -> np.ndarray:
    """H_0 (..., HISTORY_LENGTH, 45): every slot holds the first observation of an episode.

    Both simulators start (and, in training, reset) a history this way, so that a policy
    never sees an artificial jump from zeros.
    """
    observation = np.asarray(observation, dtype=float)
    return np.repeat(observation[..., None, :], HISTORY_LENGTH, axis=-2)


def push_history(history: np.ndarray, observation: np.ndarray) -> np.ndarray:
    """H_t from H_{t-1} and o_t: drop the oldest observation, append o_t last."""
    return np.concatenate([history[..., 1:, :], np.asarray(observation, dtype=float)[..., None, :]], axis=-2)
