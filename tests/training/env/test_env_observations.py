"""Observation groups: layout, scales, history semantics, and parity of o_t with the Drake system."""

import numpy as np
import pytest
import torch

from paloco_drake import privileged
from paloco_drake.go1_state import Go1State
from paloco_drake.models.go1 import constants
from paloco_drake.observation import (
    HISTORY_LENGTH,
    OBSERVATION_SCALES,
    OBSERVATION_SLICES,
    initial_history,
    push_history,
)
from paloco_drake.rotations import express_in_world
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.env.observations import CRITIC_OBSERVATION_SIZE, OBSERVATION_GROUPS


@pytest.fixture(scope="module")
def env() -> Go1MujocoEnv:
    return Go1MujocoEnv(load_env_config("smoke", {"num_envs": 4, "terrain": {"mode": "flat"}}))


def _random_state(rng: np.random.Generator) -> Go1State:
    quaternion = rng.normal(size=4)
    quaternion /= np.linalg.norm(quaternion)
    return Go1State(
        quaternion_WB=quaternion,
        p_WB=np.array([0.3, -0.2, 0.31]),
        w_WB_W=rng.normal(size=3),
        v_WB_W=rng.normal(size=3),
        joint_positions=constants.DEFAULT_JOINT_ANGLES + 0.2 * rng.normal(size=12),
        joint_velocities=3.0 * rng.normal(size=12),
    )


def test_group_shapes(env):
    observations = env.get_observations()
    assert set(observations.keys()) == set(OBSERVATION_GROUPS)
    shapes = {name: tuple(observations[name].shape) for name in OBSERVATION_GROUPS}
    assert shapes == {
        "policy": (4, 45),
        "history": (4, HISTORY_LENGTH, 45),
        "force": (4, 30),
        "terrain": (4, 187),
        "state": (4, 28),
        "critic": (4, CRITIC_OBSERVATION_SIZE),
    }
    assert CRITIC_OBSERVATION_SIZE == 45 + 30 + 28 + 187


def test_proprioceptive_slices_and_scales(env):
    rng = np.random.default_rng(1)
    state = _random_state(rng)
    env.set_world_state(0, state)
    env.commands[0] = [0.5, -0.25, 0.8]
    env.actions[0] = np.arange(12) / 10.0
    observation = env.noise_free_observation(np.array([0]))[0]
    w_WB_B = env.qvel[0, 3:6]
    np.testing.assert_allclose(observation[OBSERVATION_SLICES["base_ang_vel"]], 0.25 * w_WB_B)
    np.testing.assert_allclose(observation[OBSERVATION_SLICES["command"]], [1.0, -0.5, 0.2])
    np.testing.assert_allclose(
        observation[OBSERVATION_SLICES["joint_pos"]], state.joint_positions - constants.DEFAULT_JOINT_ANGLES
    )
    np.testing.assert_allclose(observation[OBSERVATION_SLICES["joint_vel"]], 0.05 * state.joint_velocities)
    np.testing.assert_allclose(observation[OBSERVATION_SLICES["last_action"]], np.arange(12) / 10.0)
    gravity_W = express_in_world(state.quaternion_WB, observation[OBSERVATION_SLICES["projected_gravity"]])
    np.testing.assert_allclose(gravity_W, [0.0, 0.0, -1.0], atol=1e-12)
    assert OBSERVATION_SCALES.shape == (45,)


def test_parity_with_drake_proprioceptive_observation(env):
    from pydrake.systems.framework import DiagramBuilder

    from paloco_drake.scene import add_go1_scene, encode_state
    from paloco_drake.systems.proprioceptive_observation import ProprioceptiveObservation

    scene = add_go1_scene(DiagramBuilder())
    system = ProprioceptiveObservation(scene.indexing)
    context = system.CreateDefaultContext()
    rng = np.random.default_rng(7)
    for _ in range(5):
        state = _random_state(rng)
        command = rng.uniform(-1.0, 1.0, size=3)
        last_action = rng.normal(size=12)
        system.get_plant_state_input_port().FixValue(context, encode_state(state, scene.indexing))
        system.get_command_input_port().FixValue(context, command)
        system.get_last_action_input_port().FixValue(context, last_action)
        drake_observation = system.get_observation_output_port().Eval(context)
        env.set_world_state(1, state)
        env.commands[1] = command
        env.actions[1] = last_action
        mujoco_observation = env.noise_free_observation(np.array([1]))[0]
        np.testing.assert_allclose(mujoco_observation, drake_observation, atol=1e-6, rtol=0)


def test_history_matches_push_history_and_restarts_on_reset():
    env = Go1MujocoEnv(load_env_config("smoke", {"num_envs": 3, "terrain": {"mode": "flat"}}))
    history = initial_history(env.get_observations()["policy"].numpy().astype(np.float64))
    np.testing.assert_allclose(env.get_observations()["history"].numpy(), history, rtol=0, atol=0)
    held = []
    for _ in range(HISTORY_LENGTH * 3 + 7):  # wraps the history buffer at least once
        observations, _, dones, _ = env.step(torch.zeros(3, 12))
        policy = observations["policy"].numpy().astype(np.float64)
        history = push_history(history, policy)
        reset = dones.numpy()
        history[reset] = initial_history(policy[reset])
        np.testing.assert_allclose(observations["history"].numpy(), history, rtol=0, atol=0)
        held.append((observations["history"], history.copy()))
    # A returned history stays intact for the next steps (rsl_rl copies it one step later).
    np.testing.assert_allclose(held[-2][0].numpy(), held[-2][1], rtol=0, atol=0)


def test_privileged_layouts():
    points = privileged.terrain_sample_points_H()
    assert points.shape == (187, 2)
    np.testing.assert_allclose(points[0], [-0.8, -0.5])
    np.testing.assert_allclose(points[1], [-0.8, -0.4])  # x-major: y varies fastest
    np.testing.assert_allclose(points[-1], [0.8, 0.5])
    rotated = privileged.terrain_sample_points_W(np.array([1.0, 2.0]), np.array(np.pi / 2))
    np.testing.assert_allclose(rotated[-1], [1.0 - 0.5, 2.0 + 0.8], atol=1e-12)
    flat = privileged.terrain_observation(np.array([privileged.TERRAIN_HEIGHT_OFFSET]), np.zeros((1, 187)))
    np.testing.assert_allclose(flat, 0.0, atol=1e-12)
    np.testing.assert_allclose(privileged.terrain_observation(np.array([0.4]), np.full((1, 187), 0.2)), 5.0 * -0.1)
    forces = np.zeros((1, 10, 3))
    forces[0, -1] = [20.0, -10.0, 4.0]
    force = privileged.force_observation(forces)
    np.testing.assert_allclose(force[0, -3:], np.array([20.0, -10.0, 4.0]) * privileged.FORCE_SCALE)
    state = privileged.state_observation(
        v_WB_B=np.array([[1.0, 0.0, 0.0]]),
        added_mass=np.array([0.5]),
        friction=np.array([0.8]),
        com_displacement_B=np.array([[0.01, 0.0, -0.02]]),
        foot_forces_B=np.arange(12.0).reshape(1, 4, 3),
        thigh_contact=np.array([[1.0, 0.0, 0.0, 0.0]]),
        calf_contact=np.array([[0.0, 0.0, 0.0, 1.0]]),
    )[0]
    slices = privileged.STATE_SLICES
    np.testing.assert_allclose(state[slices["base_lin_vel"]], [2.0, 0.0, 0.0])
    np.testing.assert_allclose(state[slices["added_mass"]], [0.5])
    np.testing.assert_allclose(state[slices["friction"]], [0.8])
    np.testing.assert_allclose(state[slices["com_displacement"]], [0.1, 0.0, -0.2])
    np.testing.assert_allclose(state[slices["foot_contact_forces"]], 0.01 * np.arange(12.0))
    np.testing.assert_allclose(state[slices["thigh_calf_contacts"]], [1, 0, 0, 0, 0, 0, 0, 1])


def test_standing_robot_state_observation_carries_its_weight():
    env = Go1MujocoEnv(
        load_env_config("smoke", {"num_envs": 2, "terrain": {"mode": "flat"}, "spawn_random_yaw": False})
    )
    for _ in range(60):
        observations, _, _, _ = env.step(torch.zeros(2, 12))
    state = observations["state"].numpy()
    foot_forces_B = state[:, privileged.STATE_SLICES["foot_contact_forces"]].reshape(2, 4, 3) / 0.01
    total_mass = constants.TOTAL_MASS + env.world_parameters.added_mass
    # Level and at rest: the feet carry the weight, upwards in the trunk frame.
    np.testing.assert_allclose(foot_forces_B[:, :, 2].sum(axis=1), total_mass * 9.81, rtol=0.03)
    np.testing.assert_allclose(state[:, privileged.STATE_SLICES["thigh_calf_contacts"]], 0.0)
