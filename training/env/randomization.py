"""Domain randomization: one function of (nominal model parameters, rng, config) with its ranges in config."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from training.env.config import DomainRandomizationConfig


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


def replace_rows(parameters: WorldParameters, ids: np.ndarray, new: WorldParameters) -> WorldParameters:
    """parameters with the rows ids taken from new (which has len(ids) rows)."""
    fields = {}
    for name in WorldParameters.__dataclass_fields__:
        values = np.array(getattr(parameters, name))
        values[ids] = getattr(new, name)
        fields[name] = values
    return WorldParameters(**fields)
