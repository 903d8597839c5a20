"""The observation layout and the action mapping, by hand."""

import numpy as np

from paloco_drake.action import joint_targets_from_action, pd_torque
from paloco_drake.models.go1 import constants
from paloco_drake.observation import (
    HISTORY_LENGTH,
    OBSERVATION_NOISE,
    OBSERVATION_SCALES,
    OBSERVATION_SIZE,
    OBSERVATION_SLICES,
    add_observation_noise,
    initial_history,
    projected_gravity,
    proprioceptive_observation,
    push_history,
)


def test_layout_order_sizes_and_scales():
    assert OBSERVATION_SIZE == 45
    expected = {
        "base_ang_vel": slice(0, 3),
        "projected_gravity": slice(3, 6),
        "command": slice(6, 9),
        "joint_pos": slice(9, 21),
        "joint_vel": slice(21, 33),
        "last_action": slice(33, 45),
    }
    assert OBSERVATION_SLICES == expected
    np.testing.assert_array_equal(OBSERVATION_SCALES[0:3], 0.25)
    np.testing.assert_array_equal(OBSERVATION_SCALES[6:9], [2.0, 2.0, 0.25])
    np.testing.assert_array_equal(OBSERVATION_SCALES[21:33], 0.05)
    # Noise after scaling: 0.2 * 0.25 on angular velocity, 1.5 * 0.05 on joint velocities (the paper's table).
    np.testing.assert_allclose(OBSERVATION_NOISE[0:3], 0.05)
    np.testing.assert_allclose(OBSERVATION_NOISE[21:33], 0.075)
    np.testing.assert_allclose(OBSERVATION_NOISE[9:21], 0.01)
    np.testing.assert_array_equal(OBSERVATION_NOISE[6:9], 0.0)


def test_projected_gravity_by_hand():
    np.testing.assert_allclose(projected_gravity(np.array([1.0, 0, 0, 0])), [0, 0, -1], atol=1e-15)
    # Rolled by +90 degrees about x, the body y axis points up: g_B = R^T (0, 0, -1) = (0, -1, 0).
    half = np.sqrt(0.5)
    np.testing.assert_allclose(projected_gravity(np.array([half, half, 0, 0])), [0, -1, 0], atol=1e-12)
    # Pitched nose-down by 30 degrees about y (positive pitch): gravity gains a +x component in the body.
    angle = np.deg2rad(30.0)
    quaternion = np.array([np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0])
    np.testing.assert_allclose(projected_gravity(quaternion), [np.sin(angle), 0, -np.cos(angle)], atol=1e-12)


def test_proprioceptive_observation_by_hand_and_batched():
    rng = np.random.default_rng(0)
    w_WB_B = np.array([0.4, -0.8, 1.2])
    command = np.array([1.0, -0.5, 0.8])
    joint_positions = constants.DEFAULT_JOINT_ANGLES + rng.normal(scale=0.1, size=12)
    joint_velocities = rng.normal(size=12)
    last_action = rng.normal(size=12)
    quaternion = np.array([1.0, 0.0, 0.0, 0.0])
    o = proprioceptive_observation(w_WB_B, quaternion, command, joint_positions, joint_velocities, last_action)
    np.testing.assert_allclose(o[0:3], [0.1, -0.2, 0.3])
    np.testing.assert_allclose(o[3:6], [0, 0, -1])
    np.testing.assert_allclose(o[6:9], [2.0, -1.0, 0.2])
    np.testing.assert_allclose(o[9:21], joint_positions - constants.DEFAULT_JOINT_ANGLES)
    np.testing.assert_allclose(o[21:33], 0.05 * joint_velocities)
    np.testing.assert_allclose(o[33:45], last_action)
    batch = proprioceptive_observation(
        np.tile(w_WB_B, (3, 1)),
        np.tile(quaternion, (3, 1)),
        np.tile(command, (3, 1)),
        np.tile(joint_positions, (3, 1)),
        np.tile(joint_velocities, (3, 1)),
        np.tile(last_action, (3, 1)),
    )
    assert batch.shape == (3, 45)
    np.testing.assert_allclose(batch, np.tile(o, (3, 1)))


def test_observation_noise_is_uniform_within_its_half_widths():
    rng = np.random.default_rng(1)
    noisy = add_observation_noise(np.zeros((20000, 45)), rng)
    assert np.all(np.abs(noisy) <= OBSERVATION_NOISE + 1e-12)
    np.testing.assert_allclose(np.abs(noisy).max(axis=0), OBSERVATION_NOISE, rtol=0.01)


def test_history_starts_filled_and_shifts_oldest_out():
    first = np.arange(45.0)
    history = initial_history(first)
    assert history.shape == (HISTORY_LENGTH, 45)
    np.testing.assert_array_equal(history, np.tile(first, (HISTORY_LENGTH, 1)))
    second = -np.arange(45.0)
    shifted = push_history(history, second)
    np.testing.assert_array_equal(shifted[-1], second)
    np.testing.assert_array_equal(shifted[:-1], np.tile(first, (HISTORY_LENGTH - 1, 1)))
    batched = push_history(initial_history(np.zeros((4, 45))), np.ones((4, 45)))
    assert batched.shape == (4, HISTORY_LENGTH, 45)
    np.testing.assert_array_equal(batched[:, -1], 1.0)
    np.testing.assert_array_equal(batched[:, -2], 0.0)


def test_action_mapping_by_hand():
    action = np.ones(12)
    q_star = joint_targets_from_action(action)
    expected_offsets = np.tile([0.125, 0.25, 0.25], 4)  # hip actions scaled by 0.25 * 0.5
    np.testing.assert_allclose(q_star - constants.DEFAULT_JOINT_ANGLES, expected_offsets)
    residual = joint_targets_from_action(action, residual_action=np.full(12, 2.0))
    np.testing.assert_allclose(
        residual - constants.DEFAULT_JOINT_ANGLES, np.tile([0.5, 1.0, 1.0], 4) * (0.25 + 0.1 * 2.0)
    )
    np.testing.assert_allclose(joint_targets_from_action(np.zeros(12)), constants.DEFAULT_JOINT_ANGLES)


def test_pd_torque_by_hand_and_clamped():
    q_desired = np.full(12, 0.5)
    q = np.full(12, 0.4)
    v = np.full(12, 2.0)
    # 20 * 0.1 - 0.5 * 2 = 1 N m
    np.testing.assert_allclose(pd_torque(q_desired, q, v), np.ones(12))
    far = pd_torque(np.full(12, 10.0), np.zeros(12), np.zeros(12))
    np.testing.assert_allclose(far, constants.TORQUE_LIMITS)
    np.testing.assert_allclose(pd_torque(np.full(12, -10.0), np.zeros(12), np.zeros(12)), -constants.TORQUE_LIMITS)
