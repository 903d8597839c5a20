"""Privileged observations of the teacher and critic: F_t (30), T_t (187) and S_t (28, or 40 with A_t).

Defined once, as data plus pure functions of arrays batched over leading axes, so that the
MuJoCo training env and any Drake system compute the same numbers (no simulator; numpy arrays or torch tensors,
paloco_drake.arrays).

========  ====  ============================================================================
group     size  content
========  ====  ============================================================================
F_t       30    the external force on the trunk, trunk frame, over the last 10 policy steps
                (oldest first), with uniform noise of +-2 N, scaled by FORCE_SCALE
T_t       187   terrain heights on a 17 x 11 grid around the trunk (x in -0.8..0.8 m, y in
                -0.5..0.5 m, 0.1 m apart, turned with the trunk's heading), x-major order,
                as clip(z_trunk - NOMINAL_TRUNK_HEIGHT - h, -1, 1) * 5
S_t       28    see STATE_TERMS
A_t       12    see ACTUATOR_TERMS; appended to S_t by teachers trained with the joints and
                motors randomized and observed (EncoderSizes.state_input 40), absent otherwise
========  ====  ============================================================================

The scales of S_t and F_t are not in the paper or in its facts; they are this project's
choice, picked so that typical values are of order one for the networks.
"""

from __future__ import annotations

import numpy as np

from paloco_drake.arrays import as_float, constant, namespace
from paloco_drake.models.go1 import constants
from paloco_drake.observation import ObservationTerm, term_slices

FORCE_HISTORY_LENGTH = 10
"""Policy steps of external force in F_t."""
FORCE_SCALE = 0.05
"""1/N; F_t = scale * force (a 60 N push reads 3)."""
FORCE_NOISE = 2.0
"""N; half-width of the uniform noise on each component of F_t, before scaling."""
FORCE_OBSERVATION_SIZE = FORCE_HISTORY_LENGTH * 3

TERRAIN_GRID_X = np.round(np.linspace(-0.8, 0.8, 17), 10)
"""m; sample x coordinates in the trunk's heading frame."""
TERRAIN_GRID_Y = np.round(np.linspace(-0.5, 0.5, 11), 10)
"""m; sample y coordinates in the trunk's heading frame."""
TERRAIN_OBSERVATION_SIZE = TERRAIN_GRID_X.size * TERRAIN_GRID_Y.size
TERRAIN_SCALE = 5.0
TERRAIN_HEIGHT_OFFSET = constants.NOMINAL_TRUNK_HEIGHT
"""m; subtracted so that a trunk at its nominal height over flat ground reads 0."""
TERRAIN_CLIP = 1.0
"""m; relative heights are clipped to +-this before scaling."""
TERRAIN_NOISE = 0.1
"""m; half-width of the uniform noise on each height, before scaling (noise level 1.0)."""

STATE_TERMS: tuple[ObservationTerm, ...] = (
    ObservationTerm("base_lin_vel", 3, (2.0,) * 3, noise=0.0),
    ObservationTerm("added_mass", 1, (1.0,), noise=0.0),
    ObservationTerm("friction", 1, (1.0,), noise=0.0),
    ObservationTerm("com_displacement", 3, (10.0,) * 3, noise=0.0),
    ObservationTerm("foot_contact_forces", 3 * constants.NUM_LEGS, (0.01,) * (3 * constants.NUM_LEGS), noise=0.0),
    ObservationTerm("thigh_calf_contacts", 2 * constants.NUM_LEGS, (1.0,) * (2 * constants.NUM_LEGS), noise=0.0),
)
"""S_t, in order: v_WB_B (m/s), added trunk mass (kg), friction coefficient, trunk COM displacement
(m, trunk frame), foot contact forces on each foot (N, trunk frame, leg order, x y z per foot) and
contact flags per leg (thigh, calf), leg order."""

STATE_SLICES: dict[str, slice] = term_slices(STATE_TERMS)
STATE_OBSERVATION_SIZE = sum(term.size for term in STATE_TERMS)
STATE_SCALES = np.concatenate([np.asarray(term.scale) for term in STATE_TERMS])

ACTUATOR_TERMS: tuple[ObservationTerm, ...] = (
    ObservationTerm("joint_damping", constants.NUM_LEGS, (0.5,) * constants.NUM_LEGS, noise=0.0),
    ObservationTerm("joint_friction", constants.NUM_LEGS, (3.0,) * constants.NUM_LEGS, noise=0.0),
    ObservationTerm("gain_ratios", 3, (5.0,) * 3, noise=0.0),
    ObservationTerm("action_delay", 1, (1.0,), noise=0.0),
)
"""A_t, in order: viscous damping of each leg's thigh and calf joints (N m s/rad; the abduction joint has
constants.ABDUCTION_DAMPING_FACTOR of it), each leg's mean dry joint friction (N m), the PD's Kp, Kd and the
torque limit relative to the model's, minus 1 (Kp ratio, Kd ratio, motor strength), and the action delay in
physics steps (0 or 1). The joints and motors are what a state encoder cannot see in one o_t but a history
encoder can read from the joints' step response: a policy that knows them can push harder through damped joints
instead of averaging over them."""

ACTUATOR_SLICES: dict[str, slice] = term_slices(ACTUATOR_TERMS)
ACTUATOR_OBSERVATION_SIZE = sum(term.size for term in ACTUATOR_TERMS)
ACTUATOR_SCALES = np.concatenate([np.asarray(term.scale) for term in ACTUATOR_TERMS])
STATE_WITH_ACTUATORS_SIZE = STATE_OBSERVATION_SIZE + ACTUATOR_OBSERVATION_SIZE
"""S_t followed by A_t."""
STATE_INPUT_SIZES = (STATE_OBSERVATION_SIZE, STATE_WITH_ACTUATORS_SIZE)
"""The state inputs a teacher can take: S_t alone, or S_t with A_t."""

assert ACTUATOR_OBSERVATION_SIZE == 12
assert FORCE_OBSERVATION_SIZE == 30
assert TERRAIN_OBSERVATION_SIZE == 187
assert STATE_OBSERVATION_SIZE == 28


def terrain_sample_points_H() -> np.ndarray:
    """(187, 2) sample points in the heading frame H (trunk origin, yaw only), x-major: index = ix * 11 + iy."""
    grid_x, grid_y = np.meshgrid(TERRAIN_GRID_X, TERRAIN_GRID_Y, indexing="ij")
    return np.stack([grid_x.ravel(), grid_y.ravel()], axis=-1)


def terrain_sample_points_W(p_WB_xy: np.ndarray, yaw_WB: np.ndarray) -> np.ndarray:
    """(..., 187, 2) world xy of the height samples of trunks at p_WB_xy (..., 2) with heading yaw_WB (...)."""
    points_H = terrain_sample_points_H()
    cos_yaw, sin_yaw = np.cos(yaw_WB)[..., None], np.sin(yaw_WB)[..., None]
    x_W = cos_yaw * points_H[:, 0] - sin_yaw * points_H[:, 1]
    y_W = sin_yaw * points_H[:, 0] + cos_yaw * points_H[:, 1]
    return np.stack([x_W, y_W], axis=-1) + np.asarray(p_WB_xy)[..., None, :]


def terrain_observation(trunk_height_W: np.ndarray, terrain_heights_W: np.ndarray) -> np.ndarray:
    """T_t (..., 187) from the trunk's world height (...) and the terrain heights at the samples (..., 187)."""
    xp = namespace(trunk_height_W, terrain_heights_W)
    terrain_heights_W = xp.asarray(terrain_heights_W)
    relative = xp.asarray(trunk_height_W)[..., None] - TERRAIN_HEIGHT_OFFSET - terrain_heights_W
    return xp.clip(relative, min=-TERRAIN_CLIP, max=TERRAIN_CLIP) * TERRAIN_SCALE


def force_observation(force_history_B: np.ndarray) -> np.ndarray:
    """F_t (..., 30) from the trunk-frame forces of the last 10 policy steps (..., 10, 3), oldest first."""
    xp = namespace(force_history_B)
    force_history_B = as_float(force_history_B, xp)
    return xp.reshape(force_history_B, (*force_history_B.shape[:-2], FORCE_OBSERVATION_SIZE)) * FORCE_SCALE


def state_observation(
    v_WB_B: np.ndarray,
    added_mass: np.ndarray,
    friction: np.ndarray,
    com_displacement_B: np.ndarray,
    foot_forces_B: np.ndarray,
    thigh_contact: np.ndarray,
    calf_contact: np.ndarray,
) -> np.ndarray:
    """S_t (..., 28), scaled.

    Args:
        v_WB_B: trunk velocity in the world, trunk frame (..., 3), m/s.
        added_mass: kg added to the nominal trunk mass (...).
        friction: the ground's friction coefficient (...).
        com_displacement_B: trunk COM offset from its nominal position, trunk frame (..., 3), m.
        foot_forces_B: contact force on each foot, trunk frame (..., 4, 3), N, leg order.
        thigh_contact: 1 where a thigh touches the terrain (..., 4), leg order.
        calf_contact: 1 where a calf touches the terrain (..., 4), leg order.
    """
    xp = namespace(v_WB_B, added_mass, friction, com_displacement_B, foot_forces_B, thigh_contact, calf_contact)
    foot_forces_B = as_float(foot_forces_B, xp)
    leading = tuple(foot_forces_B.shape[:-2])
    contacts = xp.stack(
        [as_float(thigh_contact, xp, foot_forces_B), as_float(calf_contact, xp, foot_forces_B)], axis=-1
    )
    raw = xp.concat(
        [
            as_float(v_WB_B, xp, foot_forces_B),
            as_float(added_mass, xp, foot_forces_B)[..., None],
            as_float(friction, xp, foot_forces_B)[..., None],
            as_float(com_displacement_B, xp, foot_forces_B),
            xp.reshape(foot_forces_B, (*leading, 3 * constants.NUM_LEGS)),
            xp.reshape(contacts, (*leading, 2 * constants.NUM_LEGS)),
        ],
        axis=-1,
    )
    return raw * constant(STATE_SCALES, raw)


def actuator_observation(
    leg_joint_damping: np.ndarray,
    leg_joint_friction: np.ndarray,
    kp_ratio: np.ndarray,
    kd_ratio: np.ndarray,
    motor_strength: np.ndarray,
    delay_steps: np.ndarray,
) -> np.ndarray:
    """A_t (..., 12), scaled.

    Args:
        leg_joint_damping: thigh and calf joint damping of each leg (..., 4), N m s/rad, leg order.
        leg_joint_friction: mean dry friction of each leg's joints (..., 4), N m, leg order.
        kp_ratio, kd_ratio: the PD gains over the model's (...).
        motor_strength: the torque limit (and output) over the model's (...).
        delay_steps: physics steps by which new joint targets reach the PD (...), 0 or 1.
    """
    xp = namespace(leg_joint_damping, leg_joint_friction, kp_ratio, kd_ratio, motor_strength, delay_steps)
    like = as_float(leg_joint_damping, xp)
    ratios = [as_float(value, xp, like) - 1.0 for value in (kp_ratio, kd_ratio, motor_strength)]
    raw = xp.concat(
        [
            like,
            as_float(leg_joint_friction, xp, like),
            xp.stack(ratios, axis=-1),
            as_float(delay_steps, xp, like)[..., None],
        ],
        axis=-1,
    )
    return raw * constant(ACTUATOR_SCALES, raw)


# The nil value of each privileged channel: what a teacher's encoder reads when that channel is blinded, to measure
# what the channel contributes (training.evaluate --blind).

BLINDABLE_CHANNELS = ("force", "terrain", "state")
"""The privileged groups a teacher evaluation can blind, one at a time."""


def nil_force_observation(like):
    """F_t of a zero force history: no external force in the last 10 steps (zeros of like's shape and kind)."""
    return like * 0.0


def nil_terrain_observation(like):
    """T_t of flat ground with the trunk at its nominal height above it (every relative height 0)."""
    return like * 0.0


def nominal_state_observation(command, like):
    """S_t (and A_t, when like has its 40 columns) of the nominal robot doing what it is told: the trunk at the
    commanded velocity (vx, vy; no vertical velocity), no added mass or COM displacement, the model's ground
    friction, its weight shared evenly by four feet (trunk frame, upright) and no thigh or calf contact; A_t of the
    model's joints and motors (no damping or friction, gains and strength ratios 1, no delay) is all zeros.

    command: (..., 3) vx (m/s), vy (m/s), wz (rad/s); like: (..., 28) or (..., 40), S_t's shape, dtype and kind."""
    nominal = like * 0.0
    velocity = STATE_SLICES["base_lin_vel"]
    nominal[..., velocity.start : velocity.start + 2] = command[..., :2] * STATE_SCALES[velocity.start]
    nominal[..., STATE_SLICES["friction"]] = constants.GROUND_FRICTION * STATE_SCALES[STATE_SLICES["friction"].start]
    forces = STATE_SLICES["foot_contact_forces"]
    weight_per_foot = constants.TOTAL_MASS * constants.STANDARD_GRAVITY / constants.NUM_LEGS
    nominal[..., forces.start + 2 : forces.stop : 3] = weight_per_foot * STATE_SCALES[forces.start + 2]
    return nominal
