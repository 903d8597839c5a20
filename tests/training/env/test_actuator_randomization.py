"""Joint and motor randomization: each drawn value reaches the physics, has its effect, is redrawn per episode;
ranges are validated; an action delay applies the new targets one physics step late."""

import mujoco
import numpy as np
import pytest
import torch

from paloco_drake.models.go1 import constants
from paloco_drake.typed_yaml import ConfigError
from training.env.config import ActuatorRandomizationConfig, load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.env.randomization import ABDUCTION_JOINTS

ALL_RANDOMIZED = {
    "joint_damping": [0.0, 2.5],
    "joint_friction": [0.0, 0.3],
    "armature": [0.005, 0.02],
    "kp_factor": [0.8, 1.2],
    "kd_factor": [0.8, 1.2],
    "motor_strength": [0.85, 1.15],
}


def _env(num_envs: int = 4, **actuators) -> Go1MujocoEnv:
    overrides = {
        "num_envs": num_envs,
        "terrain": {"mode": "flat"},
        "noise": {"noise_level": 0.0},
        "perturbation": {"kick_interval": 0.0, "max_force_xy_start": 0.0, "force_z": 0.0},
        "domain_randomization": {"actuators": actuators},
    }
    return Go1MujocoEnv(load_env_config("smoke", overrides))


def test_ranges_are_validated():
    with pytest.raises(ConfigError, match="joint_damping: must be a range"):
        ActuatorRandomizationConfig(joint_damping=(2.0, 1.0))
    with pytest.raises(ConfigError, match="joint_friction: must be at least 0"):
        ActuatorRandomizationConfig(joint_friction=(-0.1, 0.3))
    with pytest.raises(ConfigError, match="motor_strength: must be positive factors"):
        ActuatorRandomizationConfig(motor_strength=(0.0, 1.0))
    with pytest.raises(ConfigError, match="action_delay_probability: must be in"):
        ActuatorRandomizationConfig(action_delay_probability=1.5)
    with pytest.raises(ConfigError, match=r"domain_randomization\.actuators\.kp_factor"):
        load_env_config("smoke", {"domain_randomization": {"actuators": {"kp_factor": [1.2, 0.8]}}})
    assert not ActuatorRandomizationConfig().enabled


def test_every_drawn_value_reaches_each_worlds_model():
    env = _env(**ALL_RANDOMIZED)
    parameters, dof, act = env.actuator_parameters, env.training_model.joint_dof, env.training_model.actuators
    for world in range(env.num_envs):
        model = env.batch.get_model(world)
        np.testing.assert_allclose(model.dof_damping[dof], parameters.joint_damping[world])
        np.testing.assert_allclose(model.dof_frictionloss[dof], parameters.joint_friction[world])
        np.testing.assert_allclose(model.dof_armature[dof], parameters.armature[world])
        np.testing.assert_allclose(model.actuator_gainprm[act, 0], parameters.kp[world])
        np.testing.assert_allclose(-model.actuator_biasprm[act, 1], parameters.kp[world])
        np.testing.assert_allclose(-model.actuator_biasprm[act, 2], parameters.kd[world])
        np.testing.assert_allclose(model.actuator_forcerange[act, 1], parameters.torque_limit[world])
    damping = parameters.joint_damping
    np.testing.assert_allclose(damping[:, ABDUCTION_JOINTS], 0.5 * damping[:, ~ABDUCTION_JOINTS][:, ::2])
    assert np.all((damping >= 0.0) & (damping <= 2.5)) and damping.std() > 0.1
    strength = parameters.torque_limit / env.nominal_actuators.torque_limit
    np.testing.assert_allclose(strength, np.repeat(strength[:, :1], 12, axis=1))  # one motor strength per world
    assert np.all((strength >= 0.85) & (strength <= 1.15))
    log = env.step(torch.zeros(env.num_envs, 12))[3]["log"]
    assert log["randomization/joint_damping"] == pytest.approx(damping[:, ~ABDUCTION_JOINTS].mean())


def test_nothing_is_drawn_or_changed_when_off():
    plain = _env()
    assert np.all(plain.actuator_parameters.joint_damping == 0.0) and not plain.actuator_parameters.delay_steps.any()
    np.testing.assert_allclose(plain.actuator_parameters.kp, constants.KP)
    # The same seed gives the same trajectory as before the feature existed: no draw moved the random stream.
    other = _env()
    for env in (plain, other):
        env.step(torch.full((env.num_envs, 12), 0.3))
    np.testing.assert_array_equal(plain.qpos, other.qpos)


def _two_equal_worlds(env: Go1MujocoEnv) -> None:
    env.qpos[1] = env.qpos[0]
    env.qvel[1] = env.qvel[0]


def test_a_damped_joint_slows_faster_and_friction_holds_a_joint():
    env = _env(num_envs=2, joint_damping=[0.0, 2.5], joint_friction=[0.0, 0.3])
    # World 0 without damping or friction, world 1 with the most: same state, a calf swinging at 10 rad/s.
    parameters = env.actuator_parameters
    parameters.joint_damping[0], parameters.joint_damping[1] = 0.0, 2.5
    parameters.joint_friction[0], parameters.joint_friction[1] = 0.0, 0.3
    env.apply_actuator_parameters(np.arange(2))  # chosen values instead of the draws
    _two_equal_worlds(env)
    calf = env.training_model.joint_dof[2]
    env.qvel[:, calf] = 10.0
    targets = torch.zeros(2, 12)
    env.step(targets)
    speed = np.abs(env.qvel[:, calf])
    assert speed[1] < speed[0] - 0.5


def test_motor_strength_sets_each_worlds_torque_limit():
    env = _env(num_envs=2, kp_factor=[0.8, 1.2], kd_factor=[0.8, 1.2], motor_strength=[0.85, 1.15])
    _two_equal_worlds(env)
    env.step(torch.full((2, 12), 10.0))  # targets 2.5 rad away: the thigh motors saturate
    torque, limit = np.abs(env.robot_quantities().joint_torques), env.actuator_parameters.torque_limit
    assert not np.allclose(limit[0], limit[1])
    saturated = np.isclose(torque, limit)
    assert saturated[0, 1::3].all() and saturated[1, 1::3].all()  # each at its own world's limit
    assert np.all(torque <= limit + 1e-9)


def test_an_action_delay_applies_the_new_targets_one_physics_step_late():
    env = _env(num_envs=2, action_delay_probability=1.0)
    assert env.actuator_parameters.delay_steps.tolist() == [1, 1]
    env.step(torch.zeros(2, 12))
    model = env.batch.get_model(0)
    integration = mujoco.mjtState.mjSTATE_INTEGRATION
    start = np.array(env.batch.state[0])  # the last step's targets: action 0, the default pose
    action = np.linspace(-1.0, 1.0, 12)
    env.step(torch.from_numpy(np.tile(action, (2, 1))).float())

    def replay(first_substep_targets: np.ndarray) -> np.ndarray:
        data = mujoco.MjData(model)
        mujoco.mj_setState(model, data, start, integration)
        new_targets = np.array(data.ctrl)
        new_targets[env.training_model.actuators] = _targets(action)
        data.ctrl[:] = new_targets
        data.ctrl[env.training_model.actuators] = first_substep_targets
        mujoco.mj_step(model, data)
        data.ctrl[:] = new_targets
        mujoco.mj_step(model, data, nstep=constants.POLICY_DECIMATION - 1)
        return np.array(data.qpos)

    delayed = replay(_targets(np.zeros(12)))
    immediate = replay(_targets(action))
    np.testing.assert_allclose(env.qpos[0], delayed, atol=1e-9)
    assert np.abs(env.qpos[0] - immediate).max() > 1e-6


def _targets(action: np.ndarray) -> np.ndarray:
    from paloco_drake.action import joint_targets_from_action

    return joint_targets_from_action(action[None])[0]


def test_joint_values_are_redrawn_for_each_episode_of_a_world():
    env = _env(num_envs=2, **ALL_RANDOMIZED)
    before = env.actuator_parameters.joint_damping.copy()
    env.qpos[1, 2] = 0.05  # world 1 upside down on the ground: it falls and is reset
    env.qpos[1, 3:7] = [0.0, 1.0, 0.0, 0.0]
    _, _, dones, _ = env.step(torch.zeros(2, 12))
    assert dones.tolist() == [False, True]
    after = env.actuator_parameters.joint_damping
    np.testing.assert_array_equal(after[0], before[0])
    assert not np.allclose(after[1], before[1])
    np.testing.assert_allclose(env.batch.get_model(1).dof_damping[env.training_model.joint_dof], after[1])
