"""Joint and motor randomization: each drawn value reaches the physics, has its effect, is redrawn per episode;
ranges are validated; an action delay applies the new targets one physics step late; observed, the draws are A_t."""

import mujoco
import numpy as np
import pytest
import torch

from paloco_drake import privileged
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SIZE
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


def test_observed_joints_and_motors_follow_s_t_as_a_t_and_change_with_each_episode():
    plain = _env(num_envs=3, **ALL_RANDOMIZED, action_delay_probability=0.5)
    env = _env(num_envs=3, **ALL_RANDOMIZED, action_delay_probability=0.5, observed=True)
    state, critic = env.get_observations()["state"], env.get_observations()["critic"]
    assert state.shape == (3, privileged.STATE_WITH_ACTUATORS_SIZE) and critic.shape[-1] == 302
    # Observing draws nothing: S_t is the unobserved env's, A_t follows it, and the critic holds both.
    torch.testing.assert_close(state[:, : privileged.STATE_OBSERVATION_SIZE], plain.get_observations()["state"])
    a_t = state[:, privileged.STATE_OBSERVATION_SIZE :].double().numpy()
    start = OBSERVATION_SIZE + privileged.FORCE_OBSERVATION_SIZE
    torch.testing.assert_close(critic[:, start : start + privileged.STATE_WITH_ACTUATORS_SIZE], state)
    # Each entry against the drawn values, joints found by name.
    parameters, nominal = env.actuator_parameters, env.nominal_actuators
    raw = a_t / privileged.ACTUATOR_SCALES
    slices = privileged.ACTUATOR_SLICES
    for k, leg in enumerate(constants.LEG_NAMES):
        thigh = constants.JOINT_NAMES.index(f"{leg}_thigh_joint")
        leg_joints = [constants.JOINT_NAMES.index(f"{leg}_{kind}_joint") for kind in constants.JOINT_KINDS]
        np.testing.assert_allclose(raw[:, slices["joint_damping"]][:, k], parameters.joint_damping[:, thigh])
        np.testing.assert_allclose(
            raw[:, slices["joint_friction"]][:, k], parameters.joint_friction[:, leg_joints].mean(axis=1)
        )
    gains = raw[:, slices["gain_ratios"]] + 1.0
    np.testing.assert_allclose(gains[:, 0], parameters.kp[:, 0] / nominal.kp[0], rtol=1e-6)
    np.testing.assert_allclose(gains[:, 1], parameters.kd[:, 0] / nominal.kd[0], rtol=1e-6)
    np.testing.assert_allclose(gains[:, 2], parameters.torque_limit[:, 0] / nominal.torque_limit[0], rtol=1e-6)
    np.testing.assert_array_equal(raw[:, slices["action_delay"]][:, 0], parameters.delay_steps)
    assert np.abs(a_t).max() <= 1.5 and a_t.std() > 0.1  # of order one, and not constant
    # A reset redraws a world's joints, and its A_t with them.
    env.qpos[1, 2] = 0.05
    env.qpos[1, 3:7] = [0.0, 1.0, 0.0, 0.0]
    _, _, dones, _ = env.step(torch.zeros(3, 12))
    assert dones.tolist() == [False, True, False]
    after = env.get_observations()["state"][:, privileged.STATE_OBSERVATION_SIZE :].double().numpy()
    np.testing.assert_allclose(after[[0, 2]], a_t[[0, 2]], rtol=1e-6)
    assert np.abs(after[1] - a_t[1]).max() > 1e-3
    np.testing.assert_allclose(after[1], env.actuator_observation()[1], rtol=1e-6)


def test_world_draws_give_every_joint_of_a_world_the_same_damping_and_friction():
    env = _env(num_envs=6, **ALL_RANDOMIZED, joint_loss_draws="world")
    parameters = env.actuator_parameters
    damping, friction = parameters.joint_damping, parameters.joint_friction
    np.testing.assert_array_equal(damping[:, ~ABDUCTION_JOINTS], np.repeat(damping[:, 1:2], 8, axis=1))
    np.testing.assert_allclose(damping[:, ABDUCTION_JOINTS], 0.5 * damping[:, 1:2].repeat(4, axis=1))
    np.testing.assert_array_equal(friction, np.repeat(friction[:, :1], 12, axis=1))
    assert damping[:, 1].std() > 0.1 and friction[:, 0].std() > 0.01  # but they differ across worlds
    for world in range(env.num_envs):
        np.testing.assert_allclose(env.batch.get_model(world).dof_damping[env.training_model.joint_dof], damping[world])
    # Per-leg draws (the default) differ between the legs of a world.
    legs = _env(num_envs=6, **ALL_RANDOMIZED).actuator_parameters.joint_damping[:, 1::3]
    assert (legs.max(axis=1) - legs.min(axis=1)).min() > 0.0
    with pytest.raises(ConfigError, match="joint_loss_draws"):
        ActuatorRandomizationConfig(joint_loss_draws="joint")


def test_a_share_of_the_worlds_keeps_the_models_joints_and_motors():
    env = _env(num_envs=200, **ALL_RANDOMIZED, action_delay_probability=1.0, model_joint_probability=0.25)
    parameters, nominal = env.actuator_parameters, env.nominal_actuators
    model = np.all(parameters.kp == nominal.kp, axis=1)
    assert 30 <= model.sum() <= 70  # ~50 of 200
    for name in ("joint_damping", "joint_friction", "armature", "kp", "kd", "torque_limit"):
        np.testing.assert_array_equal(
            getattr(parameters, name)[model], np.broadcast_to(getattr(nominal, name), (model.sum(), 12))
        )
    assert not parameters.delay_steps[model].any() and parameters.delay_steps[~model].all()
    assert np.all(parameters.joint_damping[~model][:, 1] > 0.0)  # the others keep their draws
    for world in np.flatnonzero(model)[:3]:
        np.testing.assert_array_equal(env.batch.get_model(world).dof_damping[env.training_model.joint_dof], 0.0)
    with pytest.raises(ConfigError, match="model_joint_probability: must be in"):
        ActuatorRandomizationConfig(model_joint_probability=1.5)
