"""The Go1's left-right mirror symmetry on every vector a policy reads or writes, defined once from the layouts.

Reflecting the robot and its world in the trunk's sagittal plane (y -> -y) swaps the right and left legs and maps
each quantity as its kind says:

- a vector (velocity, gravity direction, force, COM offset): (x, y, z) -> (x, -y, z);
- an angular velocity (a pseudovector): (x, y, z) -> (-x, y, -z);
- a joint vector (angles from the default pose, velocities, actions): each leg takes its mirror leg's values,
  the hip abduction joints' negated (they turn about x; thigh and calf turn about y). The default pose is
  mirror-symmetric (hip -0.1 right, +0.1 left), so angles from it mirror like angles;
- a per-leg value (damping, contact flag, foot force): the mirror leg's value, mirrored by its kind;
- the command (vx, vy, wz) -> (vx, -vy, -wz); a height map: y samples in reverse order.

Each map is a SignedPermutation of the last axis. The maps of o_t, F_t, T_t, S_t and A_t are built term by term
from their term tables (paloco_drake.observation, paloco_drake.privileged); a term without a rule here is an
error at import, so a new term cannot silently go unmirrored. The Go1 model is mirror-symmetric but for the COMs
of its trunk (y = 2 mm) and calves (y = 1 mm on both sides), as the reference inertias give them: a mirrored
trajectory is a real one to that precision.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from paloco_drake import privileged
from paloco_drake.models.go1 import constants
from paloco_drake.observation import HISTORY_LENGTH, PROPRIOCEPTIVE_TERMS, ObservationTerm


@dataclass(frozen=True)
class SignedPermutation:
    """y[..., i] = sign[i] * x[..., source[i]]: a map of the last axis that is its own inverse here."""

    source: np.ndarray
    sign: np.ndarray

    @property
    def size(self) -> int:
        return int(self.source.size)

    def __call__(self, values):
        """The map applied to a numpy array or a torch tensor (..., size); returns the same kind."""
        if values.shape[-1] != self.size:
            raise ValueError(f"a mirror of {self.size} values got an array of {values.shape[-1]} on its last axis")
        if isinstance(values, torch.Tensor):
            source = torch.as_tensor(self.source, device=values.device)
            return values[..., source] * torch.as_tensor(self.sign, dtype=values.dtype, device=values.device)
        return np.asarray(values)[..., self.source] * self.sign

    def as_matrix(self) -> np.ndarray:
        """M with y = M x, for tests and inspection."""
        matrix = np.zeros((self.size, self.size))
        matrix[np.arange(self.size), self.source] = self.sign
        return matrix


def concatenate(parts: Sequence[SignedPermutation]) -> SignedPermutation:
    """The map of a vector made of parts laid end to end."""
    sources, signs, offset = [], [], 0
    for part in parts:
        sources.append(part.source + offset)
        signs.append(part.sign)
        offset += part.size
    return SignedPermutation(np.concatenate(sources), np.concatenate(signs).astype(float))


def repeat(part: SignedPermutation, count: int) -> SignedPermutation:
    """The map of count copies of part laid end to end (a history)."""
    return concatenate([part] * count)


def _signs(*signs: float) -> SignedPermutation:
    return SignedPermutation(np.arange(len(signs)), np.asarray(signs, dtype=float))


def _identity(size: int) -> SignedPermutation:
    return SignedPermutation(np.arange(size), np.ones(size))


def mirror_leg_name(leg: str) -> str:
    """'FR' -> 'FL', 'RL' -> 'RR': the same end of the trunk, the other side."""
    return leg[0] + {"R": "L", "L": "R"}[leg[1]]


MIRROR_LEG_INDEX = np.array([constants.LEG_NAMES.index(mirror_leg_name(leg)) for leg in constants.LEG_NAMES])
"""Leg order -> the index of each leg's mirror leg (FR <-> FL, RR <-> RL)."""

VECTOR = _signs(1.0, -1.0, 1.0)
ANGULAR_VELOCITY = _signs(-1.0, 1.0, -1.0)
COMMAND = _signs(1.0, -1.0, -1.0)


def per_leg(part: SignedPermutation) -> SignedPermutation:
    """The map of a leg-order vector of one part per leg: legs swapped with their mirrors, each part mapped."""
    source = [part.source + MIRROR_LEG_INDEX[leg] * part.size for leg in range(constants.NUM_LEGS)]
    return SignedPermutation(np.concatenate(source), np.tile(part.sign, constants.NUM_LEGS))


JOINT_SIGNS_BY_KIND = {"hip": -1.0, "thigh": 1.0, "calf": 1.0}
JOINTS = per_leg(_signs(*(JOINT_SIGNS_BY_KIND[kind] for kind in constants.JOINT_KINDS)))
"""Joint order (12): angles from the default pose, joint velocities and actions."""

_TERRAIN_COLUMNS = privileged.TERRAIN_GRID_Y.size
TERRAIN = SignedPermutation(
    (
        np.arange(privileged.TERRAIN_GRID_X.size)[:, None] * _TERRAIN_COLUMNS
        + np.arange(_TERRAIN_COLUMNS)[::-1][None, :]
    ).ravel(),
    np.ones(privileged.TERRAIN_OBSERVATION_SIZE),
)
"""T_t (187): sample (ix, iy) takes sample (ix, 10 - iy), the grid's y being symmetric about the trunk."""

TERM_MIRRORS: dict[str, SignedPermutation] = {
    # o_t
    "base_ang_vel": ANGULAR_VELOCITY,
    "projected_gravity": VECTOR,
    "command": COMMAND,
    "joint_pos": JOINTS,
    "joint_vel": JOINTS,
    "last_action": JOINTS,
    # S_t
    "base_lin_vel": VECTOR,
    "added_mass": _identity(1),
    "friction": _identity(1),
    "com_displacement": VECTOR,
    "foot_contact_forces": per_leg(VECTOR),
    "thigh_calf_contacts": per_leg(_identity(2)),
    # A_t
    "joint_damping": per_leg(_identity(1)),
    "joint_friction": per_leg(_identity(1)),
    "gain_ratios": _identity(3),
    "action_delay": _identity(1),
}
"""The mirror of each term of o_t, S_t and A_t, by name."""


def terms_mirror(terms: Sequence[ObservationTerm]) -> SignedPermutation:
    """The map of a vector of terms in order, from TERM_MIRRORS; a term without a rule is an error."""
    parts = []
    for term in terms:
        if term.name not in TERM_MIRRORS:
            raise KeyError(f"no mirror rule for the term {term.name!r}; add one to paloco_drake.symmetry.TERM_MIRRORS")
        part = TERM_MIRRORS[term.name]
        if part.size != term.size:
            raise ValueError(f"the mirror rule of {term.name!r} maps {part.size} values, the term has {term.size}")
        parts.append(part)
    return concatenate(parts)


OBSERVATION = terms_mirror(PROPRIOCEPTIVE_TERMS)
"""o_t (45)."""
HISTORY = repeat(OBSERVATION, HISTORY_LENGTH)
"""H_t flattened (2250), oldest first; a (..., 50, 45) history takes OBSERVATION on its last axis."""
ACTION = JOINTS
"""A policy action (12), and a residual action."""
FORCE = repeat(VECTOR, privileged.FORCE_HISTORY_LENGTH)
"""F_t (30): trunk-frame forces, oldest first."""
STATE = terms_mirror(privileged.STATE_TERMS)
"""S_t (28)."""
STATE_WITH_ACTUATORS = concatenate([STATE, terms_mirror(privileged.ACTUATOR_TERMS)])
"""S_t followed by A_t (40)."""


def state_mirror(state_size: int) -> SignedPermutation:
    """The mirror of a teacher's state input, S_t (28) or S_t with A_t (40)."""
    for mirror in (STATE, STATE_WITH_ACTUATORS):
        if mirror.size == state_size:
            return mirror
    raise ValueError(f"a state input has {privileged.STATE_INPUT_SIZES} values, got {state_size}")


assert OBSERVATION.size == 45 and STATE.size == 28 and STATE_WITH_ACTUATORS.size == 40
assert np.allclose(privileged.TERRAIN_GRID_Y, -privileged.TERRAIN_GRID_Y[::-1])
