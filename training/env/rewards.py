"""Reward terms: each a pure function of explicit arrays, batched over worlds (leading axis).

Every function returns the unweighted term per world; the env multiplies it by its weight
from config and by the policy time step, logs it as ``reward/<name>``, sums the terms and
(by default) clips a negative sum to zero. Bookkeeping such as air time, previous actions and
previous joint velocities lives in the env's step, not here.

The paper's table has 12 terms (tracking_lin_vel ... foot_end_position); dof_pos_limits is
from its authors' code, foot_slip, duty_factor_floor, trot_symmetry, foot_clearance and hit_heading are this
project's additions (the first four weighted in the cpu preset; hit_heading in no preset, see
experiments/heading_commands/).

Terms take numpy arrays or torch tensors (paloco_drake.arrays) and return the same kind.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from paloco_drake.arrays import constant, namespace
from paloco_drake.models.go1 import constants

FOOT_END_OFFSETS_H = np.array([[0.0, -constants.HIP_LATERAL_OFFSET], [0.0, constants.HIP_LATERAL_OFFSET]] * 2)
"""m; (4, 2) desired foot xy relative to its hip joint, heading frame: (0, -0.08) right legs, (0, 0.08) left."""


def tracking_lin_vel(command_xy: np.ndarray, v_WB_B_xy: np.ndarray, sigma: float) -> np.ndarray:
    """exp(-|v*_xy - v_xy|^2 / sigma), trunk frame."""
    xp = namespace(command_xy, v_WB_B_xy)
    return xp.exp(-xp.sum((command_xy - v_WB_B_xy) ** 2, axis=-1) / sigma)


def tracking_ang_vel(command_wz: np.ndarray, w_WB_B_z: np.ndarray, sigma: float) -> np.ndarray:
    """exp(-(w*_z - w_z)^2 / sigma)."""
    xp = namespace(command_wz, w_WB_B_z)
    return xp.exp(-((command_wz - w_WB_B_z) ** 2) / sigma)


def lin_vel_z(v_WB_B_z: np.ndarray) -> np.ndarray:
    """v_z^2, trunk frame."""
    return v_WB_B_z**2


def ang_vel_xy(w_WB_B_xy: np.ndarray) -> np.ndarray:
    """|w_xy|^2, trunk frame."""
    return namespace(w_WB_B_xy).sum(w_WB_B_xy**2, axis=-1)


def orientation(projected_gravity_xy: np.ndarray) -> np.ndarray:
    """g_x^2 + g_y^2 of the unit gravity direction in the trunk frame."""
    return namespace(projected_gravity_xy).sum(projected_gravity_xy**2, axis=-1)


def base_height(trunk_height_above_terrain: np.ndarray, target: float) -> np.ndarray:
    """(h - h*)^2."""
    return (trunk_height_above_terrain - target) ** 2


def dof_acc(joint_velocities: np.ndarray, last_joint_velocities: np.ndarray, dt: float) -> np.ndarray:
    """|(qdot_{t-1} - qdot_t) / dt|^2 over the joints, dt the policy time step."""
    return namespace(joint_velocities).sum(((last_joint_velocities - joint_velocities) / dt) ** 2, axis=-1)


def torques(joint_torques: np.ndarray) -> np.ndarray:
    """|tau|^2 over the joints."""
    return namespace(joint_torques).sum(joint_torques**2, axis=-1)


def action_rate(actions: np.ndarray, last_actions: np.ndarray) -> np.ndarray:
    """|a_{t-1} - a_t|^2, on the policy's actions as the authors' code does (the paper writes q*, which is
    the same up to the constant factor (0.25 s)^2 per joint)."""
    return namespace(actions).sum((last_actions - actions) ** 2, axis=-1)


def collision(thigh_contact: np.ndarray, calf_contact: np.ndarray) -> np.ndarray:
    """Number of thighs and calves touching the terrain (the paper's 'self collision': leg links against
    anything; the robot's own links do not collide with each other here)."""
    xp = namespace(thigh_contact, calf_contact)
    return xp.sum(thigh_contact > 0, axis=-1) + xp.sum(calf_contact > 0, axis=-1)


def feet_air_time(
    air_time_at_touchdown: np.ndarray,
    first_contact: np.ndarray,
    command_xy: np.ndarray,
    target: float,
    command_wz: np.ndarray | None = None,
) -> np.ndarray:
    """sum over feet touching down this step of (t_air - target); zero for a standing command (|v*_xy| < 0.1, and
    with `command_wz` (rad/s) also |wz*| < 0.1: then a turn in place is a command to step, not to stand)."""
    xp = namespace(air_time_at_touchdown, first_contact, command_xy)
    reward = xp.sum((air_time_at_touchdown - target) * first_contact, axis=-1)
    moving = xp.linalg.vector_norm(command_xy, axis=-1) > 0.1
    if command_wz is not None:
        moving = moving | (xp.abs(command_wz) > 0.1)
    return reward * moving


def foot_end_position(p_HipFoot_H_xy: np.ndarray, offsets_H: np.ndarray, sigma: float) -> np.ndarray:
    """sum over feet of exp(-|p_foot_xy - p_hip_xy - offset|^2 / sigma), heading frame; (..., 4, 2) in."""
    xp = namespace(p_HipFoot_H_xy)
    return xp.sum(
        xp.exp(-xp.sum((p_HipFoot_H_xy - constant(offsets_H, p_HipFoot_H_xy)) ** 2, axis=-1) / sigma), axis=-1
    )


def dof_pos_limits(
    joint_positions: np.ndarray, lower: np.ndarray, upper: np.ndarray, soft_fraction: float
) -> np.ndarray:
    """sum over joints of how far (rad) each is outside the central soft_fraction of its range."""
    xp = namespace(joint_positions)
    lower, upper = constant(lower, joint_positions), constant(upper, joint_positions)
    middle, half_range = (lower + upper) / 2.0, (upper - lower) / 2.0
    soft_lower, soft_upper = middle - soft_fraction * half_range, middle + soft_fraction * half_range
    below = xp.clip(soft_lower - joint_positions, min=0.0)
    above = xp.clip(joint_positions - soft_upper, min=0.0)
    return xp.sum(below + above, axis=-1)


def foot_slip(foot_contact: np.ndarray, v_foot_W_xy: np.ndarray) -> np.ndarray:
    """sum over feet in contact of |v_foot_xy|^2 (m/s)^2: feet that slide while loaded are a simulation
    artefact a policy should not learn to use."""
    xp = namespace(foot_contact, v_foot_W_xy)
    return xp.sum(foot_contact * xp.sum(v_foot_W_xy**2, axis=-1), axis=-1)


def duty_factor_floor(foot_duty_average: np.ndarray, floor: float) -> np.ndarray:
    """sum over feet of max(0, floor - d_foot), d_foot the foot's running duty factor: every foot must carry
    the robot part of the time (a foot that only dabs makes a three-legged shuffle)."""
    xp = namespace(foot_duty_average)
    return xp.sum(xp.clip(floor - foot_duty_average, min=0.0), axis=-1)


DIAGONAL_PAIRS = tuple(
    (constants.LEG_NAMES.index(a), constants.LEG_NAMES.index(b)) for a, b in (("FR", "RL"), ("FL", "RR"))
)
"""Leg indices of the two diagonal pairs that a trot moves together."""


def trot_symmetry(foot_contact: np.ndarray, command_xy: np.ndarray) -> np.ndarray:
    """Number of diagonal pairs (FR-RL, FL-RR) whose feet are both down or both up, 0..2; zero for a standing
    command (|v*_xy| < 0.1), as feet_air_time. A foot that dabs while its diagonal partner carries the robot
    (a limp the duty-factor floor only bounds) loses it."""
    xp = namespace(foot_contact, command_xy)
    loaded = foot_contact > 0
    agree = sum(xp.astype(loaded[..., a] == loaded[..., b], command_xy.dtype) for a, b in DIAGONAL_PAIRS)
    return agree * (xp.linalg.vector_norm(command_xy, axis=-1) > 0.1)


def foot_clearance(
    foot_clearance_above_ground: np.ndarray, foot_contact: np.ndarray, v_foot_W_xy: np.ndarray, target: float
) -> np.ndarray:
    """sum over feet off the ground of max(0, target - h_foot)^2 |v_foot_xy| (m^3/s), h_foot the foot's lowest point
    above the terrain under it: a foot that swings forward low stubs on a riser that a blind student cannot see
    (walk-these-ways' swing-height term, one-sided: a higher swing is not penalized here)."""
    xp = namespace(foot_clearance_above_ground, foot_contact, v_foot_W_xy)
    deficit = xp.clip(target - foot_clearance_above_ground, min=0.0)
    return xp.sum((1.0 - foot_contact) * deficit**2 * xp.linalg.vector_norm(v_foot_W_xy, axis=-1), axis=-1)


def hit_heading(heading_error_since_hit: np.ndarray) -> np.ndarray:
    """e^2 (rad^2), e the heading error a hit left (the env's bookkeeping: the heading minus the one at the last
    kick turned by the commanded yaw rate since, wrapped, within rewards.hit_heading_window of the kick; 0
    elsewhere)."""
    return heading_error_since_hit**2


@dataclass(frozen=True)
class RewardInputs:
    """Everything the terms read, per world (leading axis N), for one policy step."""

    command: np.ndarray
    """(N, 3) vx m/s, vy m/s, wz rad/s."""
    v_WB_B: np.ndarray
    """(N, 3) m/s."""
    w_WB_B: np.ndarray
    """(N, 3) rad/s."""
    projected_gravity: np.ndarray
    """(N, 3)."""
    trunk_height_above_terrain: np.ndarray
    """(N,) m."""
    joint_positions: np.ndarray
    """(N, 12) rad."""
    joint_velocities: np.ndarray
    """(N, 12) rad/s."""
    last_joint_velocities: np.ndarray
    """(N, 12) rad/s, one policy step earlier."""
    joint_torques: np.ndarray
    """(N, 12) N m."""
    actions: np.ndarray
    """(N, 12)."""
    last_actions: np.ndarray
    """(N, 12)."""
    thigh_contact: np.ndarray
    """(N, 4) contact counts."""
    calf_contact: np.ndarray
    """(N, 4) contact counts."""
    foot_contact: np.ndarray
    """(N, 4) 1.0 where the foot is loaded."""
    air_time_at_touchdown: np.ndarray
    """(N, 4) s; the air time that ended this step, 0 for other feet."""
    first_contact: np.ndarray
    """(N, 4) 1.0 where a foot touched down this step."""
    p_HipFoot_H_xy: np.ndarray
    """(N, 4, 2) m; foot relative to its hip joint, heading frame."""
    v_foot_W_xy: np.ndarray
    """(N, 4, 2) m/s."""
    foot_duty_average: np.ndarray
    """(N, 4) running duty factor of each foot (exponential average of its contact, 0..1)."""
    foot_clearance_above_ground: np.ndarray
    """(N, 4) m; each foot's lowest point (centre - radius) above the terrain height under its centre."""
    heading_error_since_hit: np.ndarray
    """(N,) rad; the heading a hit left against the commanded one, inside the window after a kick, else 0 (always 0
    while hit_heading has no weight: the env does not track it then)."""


@dataclass(frozen=True)
class RewardParameters:
    policy_time_step: float
    tracking_sigma: float
    yaw_rate_tracking_sigma: float
    base_height_target: float
    feet_air_time_target: float
    foot_end_sigma: float
    soft_dof_pos_limit: float
    duty_factor_floor: float
    foot_clearance_target: float
    air_time_while_turning: bool = False


RewardFunction = Callable[[RewardInputs, RewardParameters], np.ndarray]

REWARD_TERMS: dict[str, RewardFunction] = {
    "tracking_lin_vel": lambda x, p: tracking_lin_vel(x.command[:, :2], x.v_WB_B[:, :2], p.tracking_sigma),
    "tracking_ang_vel": lambda x, p: tracking_ang_vel(x.command[:, 2], x.w_WB_B[:, 2], p.yaw_rate_tracking_sigma),
    "lin_vel_z": lambda x, p: lin_vel_z(x.v_WB_B[:, 2]),
    "ang_vel_xy": lambda x, p: ang_vel_xy(x.w_WB_B[:, :2]),
    "orientation": lambda x, p: orientation(x.projected_gravity[:, :2]),
    "base_height": lambda x, p: base_height(x.trunk_height_above_terrain, p.base_height_target),
    "dof_acc": lambda x, p: dof_acc(x.joint_velocities, x.last_joint_velocities, p.policy_time_step),
    "torques": lambda x, p: torques(x.joint_torques),
    "action_rate": lambda x, p: action_rate(x.actions, x.last_actions),
    "collision": lambda x, p: collision(x.thigh_contact, x.calf_contact),
    "feet_air_time": lambda x, p: feet_air_time(
        x.air_time_at_touchdown,
        x.first_contact,
        x.command[:, :2],
        p.feet_air_time_target,
        x.command[:, 2] if p.air_time_while_turning else None,
    ),
    "foot_end_position": lambda x, p: foot_end_position(x.p_HipFoot_H_xy, FOOT_END_OFFSETS_H, p.foot_end_sigma),
    "dof_pos_limits": lambda x, p: dof_pos_limits(
        x.joint_positions, constants.JOINT_LOWER_LIMITS, constants.JOINT_UPPER_LIMITS, p.soft_dof_pos_limit
    ),
    "foot_slip": lambda x, p: foot_slip(x.foot_contact, x.v_foot_W_xy),
    "duty_factor_floor": lambda x, p: duty_factor_floor(x.foot_duty_average, p.duty_factor_floor),
    "trot_symmetry": lambda x, p: trot_symmetry(x.foot_contact, x.command[:, :2]),
    "foot_clearance": lambda x, p: foot_clearance(
        x.foot_clearance_above_ground, x.foot_contact, x.v_foot_W_xy, p.foot_clearance_target
    ),
    "hit_heading": lambda x, p: hit_heading(x.heading_error_since_hit),
}
"""Name -> term; the names are the keys of the config's reward weights."""


def check_reward_weights(weights: dict[str, float]) -> None:
    """Raises for a weight whose name is not a reward term (a typo must not become a silent zero)."""
    unknown = sorted(set(weights) - set(REWARD_TERMS))
    if unknown:
        raise ValueError(f"reward weight for unknown term {unknown[0]!r}; terms: {', '.join(REWARD_TERMS)}")


def compute_rewards(
    inputs: RewardInputs, parameters: RewardParameters, weights: dict[str, float], only_positive_total: bool
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The total reward per world and each weighted term (weight x dt x term), for terms of nonzero weight."""
    check_reward_weights(weights)
    weighted = {}
    xp = namespace(inputs.command)
    total = xp.zeros_like(inputs.command[:, 0])
    for name, weight in weights.items():
        if weight == 0.0:
            continue
        weighted[name] = weight * parameters.policy_time_step * REWARD_TERMS[name](inputs, parameters)
        total += weighted[name]
    if only_positive_total:
        total = xp.clip(total, min=0.0)
    return total, weighted
