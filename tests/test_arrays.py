"""One code path over numpy and torch (paloco_drake.arrays): the shared observation, privileged, action and reward
functions give the same numbers on torch tensors as on numpy arrays, keep a tensor's precision, and the torch
random stream replays numpy's draws when asked to."""

import numpy as np
import pytest
import torch

from paloco_drake import arrays, privileged
from paloco_drake.action import clip_action, joint_targets_from_action
from paloco_drake.observation import add_observation_noise, projected_gravity, proprioceptive_observation
from paloco_drake.rotations import (
    express_in_body,
    express_in_world,
    rotate,
    rotate_transposed,
    rotation_matrix_from_quaternion,
    yaw_from_quaternion,
)
from training.env import rewards
from training.env.config import TerrainCurriculumConfig
from training.env.terrain import generate_terrain, sample_heights

N = 7


@pytest.fixture
def rng():
    return np.random.default_rng(3)


def both(values: np.ndarray) -> tuple[np.ndarray, torch.Tensor]:
    return values, torch.from_numpy(values.copy())


def check_same(numpy_result, torch_result, rtol=1e-12, atol=1e-12):
    assert isinstance(torch_result, torch.Tensor), type(torch_result)
    assert isinstance(numpy_result, np.ndarray | float | np.floating), type(numpy_result)
    np.testing.assert_allclose(torch_result.numpy(), numpy_result, rtol=rtol, atol=atol)


def quaternions(rng, n=N):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def test_rotations_agree_on_both_kinds_and_are_rotations(rng):
    q_np, q_t = both(quaternions(rng))
    v_np, v_t = both(rng.normal(size=(N, 3)))
    R = rotation_matrix_from_quaternion(q_np)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    check_same(R, rotation_matrix_from_quaternion(q_t))
    check_same(express_in_body(q_np, v_np), express_in_body(q_t, v_t))
    check_same(express_in_world(q_np, v_np), express_in_world(q_t, v_t))
    check_same(yaw_from_quaternion(q_np), yaw_from_quaternion(q_t))
    np.testing.assert_allclose(rotate(R, rotate_transposed(R, v_np)), v_np, atol=1e-12)
    np.testing.assert_allclose(rotate_transposed(R, v_np), np.einsum("nji,nj->ni", R, v_np), atol=1e-14)


def test_observation_and_action_functions_agree_on_both_kinds(rng):
    q_np, q_t = both(quaternions(rng))
    inputs = {
        "w_WB_B": rng.normal(size=(N, 3)),
        "command": rng.uniform(-1, 1, size=(N, 3)),
        "joint_positions": rng.normal(size=(N, 12)),
        "joint_velocities": rng.normal(size=(N, 12)),
        "last_action": rng.normal(size=(N, 12)),
    }
    observation = proprioceptive_observation(quaternion_WB_wxyz=q_np, **inputs)
    observation_t = proprioceptive_observation(
        quaternion_WB_wxyz=q_t, **{name: torch.from_numpy(value) for name, value in inputs.items()}
    )
    check_same(observation, observation_t)
    check_same(projected_gravity(q_np), projected_gravity(q_t))
    action_np, action_t = both(rng.normal(scale=3.0, size=(N, 12)))
    check_same(clip_action(action_np, 2.0), clip_action(action_t, 2.0))
    check_same(joint_targets_from_action(action_np), joint_targets_from_action(action_t))
    residual_np, residual_t = both(rng.normal(size=(N, 12)))
    check_same(joint_targets_from_action(action_np, residual_np), joint_targets_from_action(action_t, residual_t))


def test_a_float32_tensor_stays_float32_on_its_device(rng):
    action = torch.from_numpy(rng.normal(size=(N, 12)).astype(np.float32))
    assert joint_targets_from_action(action).dtype == torch.float32
    assert clip_action(action, 1.0).dtype == torch.float32
    q = torch.from_numpy(quaternions(rng).astype(np.float32))
    assert rotation_matrix_from_quaternion(q).dtype == torch.float32
    observation = proprioceptive_observation(
        torch.zeros(N, 3), q, torch.zeros(N, 3), torch.zeros(N, 12), torch.zeros(N, 12), torch.zeros(N, 12)
    )
    assert observation.dtype == torch.float32 and observation.shape == (N, 45)


def test_privileged_groups_agree_on_both_kinds(rng):
    forces_np, forces_t = both(rng.normal(size=(N, 10, 3)))
    check_same(privileged.force_observation(forces_np), privileged.force_observation(forces_t))
    height_np, height_t = both(rng.uniform(0.2, 0.4, size=N))
    terrain_np, terrain_t = both(rng.normal(size=(N, 187)))
    check_same(
        privileged.terrain_observation(height_np, terrain_np), privileged.terrain_observation(height_t, terrain_t)
    )
    state_inputs = {
        "v_WB_B": rng.normal(size=(N, 3)),
        "added_mass": rng.normal(size=N),
        "friction": rng.uniform(size=N),
        "com_displacement_B": rng.normal(size=(N, 3)),
        "foot_forces_B": rng.normal(size=(N, 4, 3)),
        "thigh_contact": rng.random(size=(N, 4)) > 0.5,
        "calf_contact": rng.random(size=(N, 4)) > 0.5,
    }
    check_same(
        privileged.state_observation(**state_inputs),
        privileged.state_observation(**{name: torch.from_numpy(value) for name, value in state_inputs.items()}),
    )
    actuator_inputs = {
        "leg_joint_damping": rng.uniform(size=(N, 4)),
        "leg_joint_friction": rng.uniform(size=(N, 4)),
        "kp_ratio": rng.uniform(0.8, 1.2, size=N),
        "kd_ratio": rng.uniform(0.8, 1.2, size=N),
        "motor_strength": rng.uniform(0.8, 1.2, size=N),
        "delay_steps": rng.integers(0, 2, size=N),
    }
    check_same(
        privileged.actuator_observation(**actuator_inputs),
        privileged.actuator_observation(**{name: torch.from_numpy(value) for name, value in actuator_inputs.items()}),
    )


def test_every_reward_term_agrees_on_both_kinds(rng):
    shapes = {name: None for name in rewards.RewardInputs.__dataclass_fields__}
    shapes.update(
        command=(N, 3), v_WB_B=(N, 3), w_WB_B=(N, 3), projected_gravity=(N, 3), trunk_height_above_terrain=(N,),
        joint_positions=(N, 12), joint_velocities=(N, 12), last_joint_velocities=(N, 12), joint_torques=(N, 12),
        actions=(N, 12), last_actions=(N, 12), thigh_contact=(N, 4), calf_contact=(N, 4), foot_contact=(N, 4),
        air_time_at_touchdown=(N, 4), first_contact=(N, 4), p_HipFoot_H_xy=(N, 4, 2), v_foot_W_xy=(N, 4, 2),
        foot_duty_average=(N, 4), foot_clearance_above_ground=(N, 4), heading_error_since_hit=(N,),
    )  # fmt: skip
    values = {name: rng.normal(size=shape) for name, shape in shapes.items()}
    for name in ("foot_contact", "first_contact", "thigh_contact", "calf_contact"):
        values[name] = (rng.random(size=(N, 4)) > 0.5).astype(float)
    inputs_np = rewards.RewardInputs(**values)
    inputs_t = rewards.RewardInputs(**{name: torch.from_numpy(value) for name, value in values.items()})
    parameters = rewards.RewardParameters(0.02, 0.25, 0.25, 0.3, 0.5, 0.01, 0.9, 0.2, 0.05)
    for term in rewards.REWARD_TERMS.values():
        check_same(np.asarray(term(inputs_np, parameters), dtype=float), term(inputs_t, parameters).double())
    weights = dict.fromkeys(rewards.REWARD_TERMS, -0.5) | {"tracking_lin_vel": 2.0}
    total_np, _ = rewards.compute_rewards(inputs_np, parameters, weights, only_positive_total=True)
    total_t, _ = rewards.compute_rewards(inputs_t, parameters, weights, only_positive_total=True)
    check_same(total_np, total_t)


def test_terrain_heights_agree_on_both_kinds_also_off_the_map_and_in_float32():
    terrain = generate_terrain(
        TerrainCurriculumConfig(num_levels=2, num_columns=2, max_initial_level=0), np.random.default_rng(0)
    )
    size_x, size_y = terrain.size_W
    points = np.random.default_rng(1).uniform(-1.0, max(size_x, size_y) + 1.0, size=(50, 2))
    points[0] = (size_x, size_y)  # the far corner: the last cell's edge
    points[1] = np.nan  # a world that blew up reads a height, not an index made from NaN
    check_same(sample_heights(terrain, points), sample_heights(terrain, torch.from_numpy(points)))
    single = sample_heights(terrain, torch.from_numpy(points.astype(np.float32)))
    assert single.dtype == torch.float32
    np.testing.assert_allclose(single.numpy(), sample_heights(terrain, points), atol=1e-4)


def test_the_torch_stream_replays_numpys_draws_or_draws_its_own_reproducibly():
    host = np.random.default_rng(5)
    stream = arrays.TorchRandom(5, "cpu", torch.float64, host=np.random.default_rng(5))
    np.testing.assert_array_equal(stream.uniform(-2.0, 3.0, size=(4, 3)).numpy(), host.uniform(-2.0, 3.0, size=(4, 3)))
    np.testing.assert_array_equal(stream.random(6, dtype=np.float32).numpy(), host.random(6, dtype=np.float32))
    np.testing.assert_array_equal(stream.integers(0, 9, size=5).numpy(), host.integers(0, 9, size=5))
    own = arrays.TorchRandom((5, 2), "cpu")
    state = own.state()
    first = own.uniform(-1.0, 1.0, size=100)
    assert first.dtype == torch.float32 and -1.0 <= float(first.min()) and float(first.max()) < 1.0
    own.set_state(state)
    torch.testing.assert_close(own.uniform(-1.0, 1.0, size=100), first, rtol=0, atol=0)
    own.seed((5, 2))
    torch.testing.assert_close(own.uniform(-1.0, 1.0, size=100), first, rtol=0, atol=0)
    own.seed((5, 3))
    assert not torch.equal(own.uniform(-1.0, 1.0, size=100), first)
    noisy = add_observation_noise(torch.zeros(3, 45), own, 1.0)
    assert noisy.shape == (3, 45) and float(noisy.abs().max()) > 0.0


def test_a_constant_is_copied_to_a_device_once_per_precision():
    values = np.arange(4.0)
    like = torch.zeros(2, dtype=torch.float32)
    first = arrays.constant(values, like)
    assert first.dtype == torch.float32 and arrays.constant(values, like) is first
    assert arrays.constant(values, like.double()).dtype == torch.float64
    assert arrays.constant(values, np.zeros(2)) is values
    mask = arrays.constant(np.array([True, False]), like)
    assert mask.dtype == torch.bool
