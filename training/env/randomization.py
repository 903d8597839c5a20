"""Domain randomization: one function of (nominal model parameters, rng, config) with its ranges in config.

The draws are of the kind rng draws (a numpy Generator, or paloco_drake.arrays.TorchRandom on a device); the
nominal values must be of the same kind (``on(like)``)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from paloco_drake.arrays import as_float, constant, copy, device, namespace
from paloco_drake.models.go1 import constants
from training.env.config import ActuatorRandomizationConfig, DomainRandomizationConfig


@dataclass(frozen=True)
class NominalParameters:
    """The unrandomized values of what randomization changes."""

    trunk_mass: float
    """kg."""
    trunk_com_B: np.ndarray
    """m; (3,) trunk COM in the trunk frame."""

    @staticmethod
    def from_model(model: mujoco.MjModel, trunk_body: int) -> NominalParameters:
        return NominalParameters(
            trunk_mass=float(model.body_mass[trunk_body]), trunk_com_B=np.array(model.body_ipos[trunk_body])
        )

    def on(self, like) -> NominalParameters:
        """These values as arrays of like's kind, device and float precision."""
        return NominalParameters(self.trunk_mass, as_float(self.trunk_com_B, namespace(like), like))


@dataclass(frozen=True)
class WorldParameters:
    """Randomized physical parameters, one row per world; also the privileged part of S_t."""

    added_mass: np.ndarray
    """kg; (N,) added to the nominal trunk mass."""
    com_displacement_B: np.ndarray
    """m; (N, 3) added to the nominal trunk COM, trunk frame."""
    friction: np.ndarray
    """(N,) ground friction coefficient."""
    trunk_mass: np.ndarray
    """kg; (N,) the trunk mass each world simulates."""
    trunk_com_B: np.ndarray
    """m; (N, 3) the trunk COM each world simulates."""


def randomize(
    nominal: NominalParameters, rng: np.random.Generator, config: DomainRandomizationConfig, num_worlds: int
) -> WorldParameters:
    """Independent uniform draws within the config's ranges for num_worlds worlds."""
    added_mass = rng.uniform(*config.added_mass, size=num_worlds)
    com_displacement = rng.uniform(*config.com_displacement, size=(num_worlds, 3))
    friction = rng.uniform(*config.friction, size=num_worlds)
    return WorldParameters(
        added_mass=added_mass,
        com_displacement_B=com_displacement,
        friction=friction,
        trunk_mass=nominal.trunk_mass + added_mass,
        trunk_com_B=nominal.trunk_com_B + com_displacement,
    )


def replace_rows(parameters, ids: np.ndarray, new):
    """parameters (WorldParameters or ActuatorParameters) with the rows ids taken from new (len(ids) rows)."""
    fields = {}
    for field in dataclasses.fields(parameters):
        values = copy(getattr(parameters, field.name))
        values[ids] = getattr(new, field.name)
        fields[field.name] = values
    return type(parameters)(**fields)


ABDUCTION_JOINTS = np.array([kind == "hip" for leg in constants.LEG_NAMES for kind in constants.JOINT_KINDS])
"""Joint order mask of the hip abduction joints."""
ABDUCTION_JOINT_INDICES = np.flatnonzero(ABDUCTION_JOINTS)
LEG_JOINT_INDICES = np.flatnonzero(~ABDUCTION_JOINTS)
"""The thigh and calf joints, joint order (index arrays: on a GPU a mask index waits for the device)."""


@dataclass(frozen=True)
class NominalActuators:
    """The model's joint and motor values, joint order (12,)."""

    joint_damping: np.ndarray
    joint_friction: np.ndarray
    armature: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    torque_limit: np.ndarray

    @staticmethod
    def from_model(model: mujoco.MjModel, joint_dof: np.ndarray, actuators: np.ndarray) -> NominalActuators:
        # The position servos' force is gain * ctrl + bias1 * q + bias2 * qdot with bias1 = -Kp, bias2 = -Kd.
        return NominalActuators(
            joint_damping=np.array(model.dof_damping[joint_dof]),
            joint_friction=np.array(model.dof_frictionloss[joint_dof]),
            armature=np.array(model.dof_armature[joint_dof]),
            kp=np.array(model.actuator_gainprm[actuators, 0]),
            kd=-np.array(model.actuator_biasprm[actuators, 2]),
            torque_limit=np.array(model.actuator_forcerange[actuators, 1]),
        )

    def on(self, like) -> NominalActuators:
        """These values as arrays of like's kind, device and float precision."""
        xp = namespace(like)
        return NominalActuators(**{f.name: as_float(getattr(self, f.name), xp, like) for f in dataclasses.fields(self)})


@dataclass(frozen=True)
class ActuatorParameters:
    """Joint and motor values per world: (N, 12) in joint order, delay_steps (N,)."""

    joint_damping: np.ndarray
    """N m s/rad."""
    joint_friction: np.ndarray
    """N m."""
    armature: np.ndarray
    """kg m^2."""
    kp: np.ndarray
    """N m/rad, motor strength included."""
    kd: np.ndarray
    """N m s/rad, motor strength included."""
    torque_limit: np.ndarray
    """N m, motor strength included."""
    delay_steps: np.ndarray
    """Physics steps (0 or 1) by which new joint targets reach the PD."""


def randomize_actuators(
    nominal: NominalActuators,
    rng: np.random.Generator,
    config: ActuatorRandomizationConfig,
    num_worlds: int,
    range_scale: float = 1.0,
) -> ActuatorParameters:
    """Draws for num_worlds worlds; a range left None keeps the nominal value and draws nothing.

    range_scale: the actuator range curriculum's scale s in [0, 1]; each joint and motor value is the model's plus
    s times (its draw minus the model's), and the delay's chance is s times action_delay_probability (1: the
    configured ranges; 0: the model's joints and motors, the draws still made, so that the random stream does not
    depend on s)."""

    xp, like = namespace(nominal.kp), nominal.kp

    def per_world(values: np.ndarray) -> np.ndarray:
        return copy(xp.broadcast_to(values, (num_worlds, constants.NUM_JOINTS)))

    def factor(bounds: tuple[float, float] | None) -> np.ndarray:
        if bounds is None:
            return xp.ones((num_worlds, 1), dtype=like.dtype, device=device(like))
        return rng.uniform(*bounds, size=(num_worlds, 1))

    per_world_draws = config.joint_loss_draws == "world"
    damping = per_world(nominal.joint_damping)
    if config.joint_damping is not None:
        draw = rng.uniform(*config.joint_damping, size=(num_worlds, 1 if per_world_draws else constants.NUM_LEGS))
        damping = xp.repeat(draw, constants.NUM_JOINTS // draw.shape[1], axis=1)
        damping[:, constant(ABDUCTION_JOINT_INDICES, like)] *= config.abduction_damping_factor
    friction = per_world(nominal.joint_friction)
    if config.joint_friction is not None:
        draw = rng.uniform(*config.joint_friction, size=(num_worlds, 1 if per_world_draws else constants.NUM_JOINTS))
        friction = xp.repeat(draw, constants.NUM_JOINTS // draw.shape[1], axis=1)
    armature = per_world(nominal.armature)
    if config.armature is not None:
        armature = rng.uniform(*config.armature, size=(num_worlds, constants.NUM_JOINTS))
    kp_factor, kd_factor, strength = factor(config.kp_factor), factor(config.kd_factor), factor(config.motor_strength)
    delay = xp.zeros(num_worlds, dtype=xp.int64, device=device(like))
    if config.action_delay_probability > 0.0:
        delay = xp.astype(rng.random(num_worlds) < range_scale * config.action_delay_probability, xp.int64)
    kp = per_world(nominal.kp) * kp_factor * strength
    kd = per_world(nominal.kd) * kd_factor * strength
    torque_limit = per_world(nominal.torque_limit) * strength
    values = (damping, friction, armature, kp, kd, torque_limit)
    model_values = (
        nominal.joint_damping,
        nominal.joint_friction,
        nominal.armature,
        nominal.kp,
        nominal.kd,
        nominal.torque_limit,
    )
    if range_scale < 1.0:
        values = tuple(model + range_scale * (value - model) for value, model in zip(values, model_values))
    if config.model_joint_probability > 0.0:
        # Worlds that keep the model's joints and motors: the corner of every range that the gait criteria are
        # measured at, which independent draws almost never reach together.
        model_worlds = rng.random(num_worlds) < config.model_joint_probability
        values = tuple(xp.where(model_worlds[:, None], model, value) for value, model in zip(values, model_values))
        delay = xp.where(model_worlds, 0, delay)
    damping, friction, armature, kp, kd, torque_limit = values
    return ActuatorParameters(
        joint_damping=damping,
        joint_friction=friction,
        armature=armature,
        kp=kp,
        kd=kd,
        torque_limit=torque_limit,
        delay_steps=delay,
    )
