"""The mirror maps of paloco_drake.symmetry against the layout functions they mirror, quantity by quantity."""

import numpy as np
import pytest
import torch

from paloco_drake import privileged, symmetry
from paloco_drake.models.go1 import constants
from paloco_drake.observation import PROPRIOCEPTIVE_TERMS, ObservationTerm, proprioceptive_observation

RNG = np.random.default_rng(7)
REFLECTION = np.diag([1.0, -1.0, 1.0])
"""y -> -y, the sagittal-plane reflection."""


def _mirror_joints_by_name(values: np.ndarray) -> np.ndarray:
    """Joint-order values of the mirrored robot, leg by leg from the names: hip negated."""
    by_name = dict(zip(constants.JOINT_NAMES, values))
    mirrored = []
    for leg in constants.LEG_NAMES:
        for kind in constants.JOINT_KINDS:
            value = by_name[f"{symmetry.mirror_leg_name(leg)}_{kind}_joint"]
            mirrored.append(-value if kind == "hip" else value)
    return np.array(mirrored)


def _mirror_quaternion(quaternion_wxyz: np.ndarray) -> np.ndarray:
    """R -> M R M for the reflection M: rotations about x and z change sense, about y they keep it."""
    w, x, y, z = quaternion_wxyz
    return np.array([w, -x, y, -z])


def _random_quaternion() -> np.ndarray:
    quaternion = RNG.normal(size=4)
    return quaternion / np.linalg.norm(quaternion)


@pytest.mark.parametrize(
    "mirror",
    [
        symmetry.OBSERVATION,
        symmetry.ACTION,
        symmetry.FORCE,
        symmetry.TERRAIN,
        symmetry.STATE,
        symmetry.STATE_WITH_ACTUATORS,
    ],
    ids=["observation", "action", "force", "terrain", "state", "state_with_actuators"],
)
def test_every_mirror_is_an_involution_and_a_signed_permutation(mirror):
    matrix = mirror.as_matrix()
    np.testing.assert_array_equal(matrix @ matrix, np.eye(mirror.size))
    assert sorted(mirror.source.tolist()) == list(range(mirror.size))
    assert set(np.unique(mirror.sign)) <= {-1.0, 1.0}
    values = RNG.normal(size=(5, mirror.size))
    np.testing.assert_array_equal(mirror(mirror(values)), values)
    np.testing.assert_allclose(mirror(torch.from_numpy(values)).numpy(), mirror(values))


def test_the_observation_mirror_is_the_observation_of_the_mirrored_robot():
    w_WB_B = RNG.normal(size=3)
    quaternion = _random_quaternion()
    command = np.array([0.7, 0.4, -0.6])
    joint_positions = constants.DEFAULT_JOINT_ANGLES + RNG.normal(0.0, 0.3, size=12)
    joint_velocities = RNG.normal(0.0, 3.0, size=12)
    last_action = RNG.normal(size=12)
    observation = proprioceptive_observation(
        w_WB_B, quaternion, command, joint_positions, joint_velocities, last_action
    )
    mirrored_robot = proprioceptive_observation(
        -REFLECTION @ w_WB_B,  # a pseudovector: det(M) M w
        _mirror_quaternion(quaternion),
        command * [1.0, -1.0, -1.0],
        _mirror_joints_by_name(joint_positions),  # the default pose is mirror-symmetric
        _mirror_joints_by_name(joint_velocities),
        _mirror_joints_by_name(last_action),
    )
    np.testing.assert_allclose(symmetry.OBSERVATION(observation), mirrored_robot, atol=1e-12)
    np.testing.assert_allclose(_mirror_joints_by_name(constants.DEFAULT_JOINT_ANGLES), constants.DEFAULT_JOINT_ANGLES)


def test_the_state_mirror_is_the_state_of_the_mirrored_robot():
    v_WB_B, com_B = RNG.normal(size=3), RNG.normal(0.0, 0.02, size=3)
    foot_forces_B = RNG.normal(0.0, 50.0, size=(4, 3))
    thigh, calf = np.array([1.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0, 1.0])
    state = privileged.state_observation(v_WB_B, 0.4, 0.8, com_B, foot_forces_B, thigh, calf)
    swap = symmetry.MIRROR_LEG_INDEX
    mirrored_robot = privileged.state_observation(
        REFLECTION @ v_WB_B, 0.4, 0.8, REFLECTION @ com_B, foot_forces_B[swap] @ REFLECTION, thigh[swap], calf[swap]
    )
    np.testing.assert_allclose(symmetry.STATE(state), mirrored_robot, atol=1e-12)

    damping, friction = np.array([0.1, 0.5, 1.5, 2.0]), np.array([0.0, 0.1, 0.2, 0.3])
    actuators = privileged.actuator_observation(damping, friction, 1.1, 0.9, 1.05, 1)
    mirrored_actuators = privileged.actuator_observation(damping[swap], friction[swap], 1.1, 0.9, 1.05, 1)
    np.testing.assert_allclose(
        symmetry.STATE_WITH_ACTUATORS(np.concatenate([state, actuators])),
        np.concatenate([mirrored_robot, mirrored_actuators]),
        atol=1e-12,
    )


def test_the_terrain_and_force_mirrors_are_those_of_the_mirrored_world():
    def ground(xy: np.ndarray) -> np.ndarray:  # an asymmetric terrain
        return 0.1 * np.sin(3.0 * xy[..., 0]) + 0.2 * xy[..., 1] + 0.05 * xy[..., 1] ** 2

    p_WB_xy, yaw = np.array([0.3, -0.2]), 0.4
    points = privileged.terrain_sample_points_W(p_WB_xy, np.array(yaw))
    mirrored_points = privileged.terrain_sample_points_W(p_WB_xy * [1.0, -1.0], np.array(-yaw))
    terrain = privileged.terrain_observation(np.array(0.35), ground(points))
    mirrored_world = privileged.terrain_observation(np.array(0.35), ground(mirrored_points * [1.0, -1.0]))
    np.testing.assert_allclose(symmetry.TERRAIN(terrain), mirrored_world, atol=1e-12)

    forces_B = RNG.normal(0.0, 30.0, size=(10, 3))
    np.testing.assert_allclose(
        symmetry.FORCE(privileged.force_observation(forces_B)), privileged.force_observation(forces_B @ REFLECTION)
    )


def test_a_term_without_a_rule_or_of_the_wrong_size_is_refused():
    with pytest.raises(KeyError, match="no mirror rule for the term 'foot_temperature'"):
        symmetry.terms_mirror((*PROPRIOCEPTIVE_TERMS, ObservationTerm("foot_temperature", 4, (1.0,) * 4, noise=0.0)))
    with pytest.raises(ValueError, match="the mirror rule of 'command' maps 3 values, the term has 2"):
        symmetry.terms_mirror((ObservationTerm("command", 2, (1.0, 1.0), noise=0.0),))
    with pytest.raises(ValueError, match="a mirror of 45 values got an array of 44"):
        symmetry.OBSERVATION(np.zeros(44))
    with pytest.raises(ValueError, match="a state input has"):
        symmetry.state_mirror(30)
