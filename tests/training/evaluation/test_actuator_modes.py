"""training.evaluate's --actuators: which joints and motors each mode gives the evaluation env."""

import pytest

from training.env.config import load_env_config
from training.evaluation.protocols import ACTUATOR_MODES, with_actuators

RANGES = {
    "joint_damping": [0.0, 2.5],
    "joint_friction": [0.0, 0.3],
    "armature": [0.005, 0.02],
    "kp_factor": [0.8, 1.2],
    "kd_factor": [0.8, 1.2],
    "motor_strength": [0.85, 1.15],
    "action_delay_probability": 0.5,
}


def _actuators(mode: str):
    config = load_env_config("smoke", {"domain_randomization": {"actuators": RANGES}})
    return with_actuators(config, mode).domain_randomization.actuators


def test_nominal_turns_every_range_off_and_training_keeps_them():
    assert not _actuators("nominal").enabled
    training = _actuators("training")
    assert training.joint_damping == (0.0, 2.5) and training.action_delay_probability == 0.5


@pytest.mark.parametrize(
    "mode, damping, kp, motor, delay",
    [("low", 0.0, 0.8, 0.85, 0.0), ("high", 2.5, 1.2, 1.15, 1.0), ("weak", 2.5, 0.8, 0.85, 1.0)],
)
def test_the_ends_of_the_ranges(mode, damping, kp, motor, delay):
    actuators = _actuators(mode)
    assert actuators.joint_damping == (damping, damping)
    assert actuators.kp_factor == (kp, kp)
    assert actuators.motor_strength == (motor, motor)
    assert actuators.action_delay_probability == delay


def test_a_range_the_preset_leaves_off_stays_off_and_an_unknown_mode_is_refused():
    actuators = with_actuators(load_env_config("smoke"), "weak").domain_randomization.actuators
    assert actuators.joint_damping is None and actuators.action_delay_probability == 0.0
    assert set(ACTUATOR_MODES) == {"nominal", "training", "low", "high", "weak"}
    with pytest.raises(ValueError, match="actuators mode"):
        with_actuators(load_env_config("smoke"), "strong")


def test_the_cli_records_a_non_nominal_mode(capsys):
    from training.evaluate import main

    assert (
        main(
            [
                "--policy",
                "paloco",
                "--preset",
                "smoke",
                "--num-envs",
                "2",
                "--duration",
                "0.5",
                "--settle",
                "0.1",
                "--actuators",
                "weak",
                "--json",
            ]
        )
        == 0
    )
    assert '"actuators": "weak"' in capsys.readouterr().out


def test_a_policy_is_evaluated_at_the_action_clip_it_was_trained_with():
    from paloco_drake.policies import load_policy
    from training.evaluation.protocols import env_config_for_policy

    cpu = load_env_config("cpu")
    assert cpu.action_clip == 10.0
    mefa = load_policy("mefa")
    for clip in (3.0, 100.0):
        mefa.action_clip = clip
        assert env_config_for_policy(cpu, mefa).action_clip == clip
    # A module of one's own without a clip runs at the preset's.
    assert env_config_for_policy(cpu, load_policy("default_pose")).action_clip == 10.0


def test_an_evaluation_env_gets_the_corner_under_a_preset_whose_range_curriculum_starts_at_the_model():
    import numpy as np

    from training.env.go1_env import Go1MujocoEnv
    from training.evaluation.protocols import evaluation_env_config, with_joint_losses

    # The cpu preset's new runs start at the model's joints and motors (range_curriculum start 0).
    base = load_env_config(
        "smoke", {"domain_randomization": {"actuators": {**RANGES, "range_curriculum": {"start": 0.0}}}}
    )
    weak = Go1MujocoEnv(evaluation_env_config(base, 2, 1.0, (1.0, 0.0, 0.0), 0, actuators="weak"))
    nominal = weak.nominal_actuators
    np.testing.assert_allclose(weak.actuator_parameters.kp, 0.8 * 0.85 * np.broadcast_to(nominal.kp, (2, 12)))
    np.testing.assert_allclose(
        weak.actuator_parameters.torque_limit, 0.85 * np.broadcast_to(nominal.torque_limit, (2, 12))
    )
    assert np.all(weak.actuator_parameters.delay_steps == 1)
    weak.close()
    damped_config = evaluation_env_config(base, 2, 1.0, (1.0, 0.0, 0.0), 0, actuators="training")
    damped = Go1MujocoEnv(with_joint_losses(damped_config, 2.0, 0.2))
    assert np.all(damped.actuator_parameters.joint_friction == 0.2)
    assert np.all(damped.actuator_parameters.joint_damping.max(axis=1) == 2.0)
    damped.close()
