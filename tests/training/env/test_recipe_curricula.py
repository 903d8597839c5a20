"""The from-scratch recipe's curricula: the actuator range and reward shaping scales grow only on their tracking
criterion, land on 1, pull each joint and motor draw towards the model's value, and hold the tiles back until full."""

import numpy as np
import pytest

from paloco_drake.typed_yaml import ConfigError
from training.env.config import ActuatorRandomizationConfig, ScaleCurriculumConfig, load_env_config
from training.env.curricula import Curricula, next_scale
from training.env.go1_env import Go1MujocoEnv
from training.env.randomization import NominalActuators, randomize_actuators

RANGES = {
    "joint_damping": [0.0, 2.5],
    "joint_friction": [0.0, 0.3],
    "armature": [0.005, 0.02],
    "kp_factor": [0.8, 1.2],
    "kd_factor": [0.8, 1.2],
    "motor_strength": [0.85, 1.15],
    "action_delay_probability": 0.5,
}
SCALES = {"start": 0.0, "step": 0.2, "tracking_threshold": 0.6}


def _curricula(flat_until_complete: bool) -> Curricula:
    config = load_env_config(
        "smoke",
        {
            "terrain": {"mode": "flat_then_curriculum", "flat_until_curricula_complete": flat_until_complete},
            "perturbation": {"curriculum_interval": 0.02},
            "domain_randomization": {"actuators": {**RANGES, "range_curriculum": SCALES}},
            "rewards": {"shaping_terms": ["action_rate"], "shaping_curriculum": SCALES},
        },
    )
    return Curricula(config, np.random.default_rng(0), 2)


def _check(curricula: Curricula, tracking: float):
    curricula.tick()
    curricula.end_episodes(np.array([0]), np.array([True]), np.array([False]), np.array([tracking]))
    return curricula.decide()


def test_a_scale_grows_only_above_its_threshold_and_lands_on_one():
    config = ScaleCurriculumConfig(start=0.0, step=0.1, tracking_threshold=0.6)
    assert next_scale(0.3, 0.6, config) == 0.3  # at the threshold: no
    assert next_scale(0.3, 0.2, config) == 0.3
    scale = 0.0
    for _ in range(10):
        scale = next_scale(scale, 0.61, config)
    assert scale == 1.0  # exactly: ten 0.1 steps sum to 0.9999999999999999
    assert next_scale(scale, 0.9, config) == 1.0


def test_the_scales_widen_on_tracking_and_the_tiles_wait_one_check_after_they_fill():
    curricula = _curricula(flat_until_complete=True)
    assert curricula.actuator_range_scale == 0.0 and curricula.shaping_scale == 0.0
    assert not _check(curricula, 0.5).start_terrain
    assert curricula.actuator_range_scale == 0.0 and curricula.shaping_scale == 0.0  # below 0.6: nothing moves
    for expected in (0.2, 0.4, 0.6, 0.8):
        assert not _check(curricula, 0.9).start_terrain
        assert curricula.actuator_range_scale == pytest.approx(expected) and curricula.shaping_scale == pytest.approx(
            expected
        )
    assert not _check(curricula, 0.9).start_terrain  # the check that fills the scales does not also bring the tiles
    assert curricula.scales_complete and curricula.actuator_range_scale == 1.0
    assert _check(curricula, 0.9).start_terrain
    state = curricula.state_dict()
    restored = _curricula(flat_until_complete=True)
    restored.load_state_dict(state)
    assert restored.actuator_range_scale == 1.0 and restored.shaping_scale == 1.0
    del state["actuator_range_scale"], state["shaping_scale"]
    restored.load_state_dict(state)  # a checkpoint from before the scales trained under the full ranges
    assert restored.scales_complete


def test_without_the_wait_the_tiles_come_on_tracking_alone():
    curricula = _curricula(flat_until_complete=False)
    assert _check(curricula, 0.9).start_terrain and curricula.actuator_range_scale == pytest.approx(0.2)


def test_each_joint_and_motor_draw_is_pulled_towards_the_models_value_by_the_scale():
    config = ActuatorRandomizationConfig(**{name: tuple(v) if isinstance(v, list) else v for name, v in RANGES.items()})
    nominal = NominalActuators(
        joint_damping=np.full(12, 0.1),
        joint_friction=np.zeros(12),
        armature=np.full(12, 0.01),
        kp=np.full(12, 20.0),
        kd=np.full(12, 0.5),
        torque_limit=np.full(12, 23.7),
    )
    full = randomize_actuators(nominal, np.random.default_rng(5), config, 64, 1.0)
    for scale in (0.0, 0.4):
        scaled = randomize_actuators(nominal, np.random.default_rng(5), config, 64, scale)
        for name in ("joint_damping", "joint_friction", "armature", "kp", "kd", "torque_limit"):
            model = getattr(nominal, name)
            np.testing.assert_allclose(getattr(scaled, name), model + scale * (getattr(full, name) - model), atol=1e-12)
    assert randomize_actuators(nominal, np.random.default_rng(5), config, 64, 0.0).delay_steps.sum() == 0
    assert full.delay_steps.sum() > 0


def test_the_shaping_scale_multiplies_only_the_shaping_terms_weights():
    config = load_env_config(
        "smoke",
        {
            "num_envs": 2,
            "terrain": {"mode": "flat"},
            "rewards": {"shaping_terms": ["action_rate"], "shaping_curriculum": {**SCALES, "start": 0.4}},
        },
    )
    env = Go1MujocoEnv(config)
    weights = env.reward_weights()
    assert weights["action_rate"] == pytest.approx(0.4 * config.rewards.weights["action_rate"])
    assert {name: w for name, w in weights.items() if name != "action_rate"} == {
        name: w for name, w in config.rewards.weights.items() if name != "action_rate"
    }


def test_bad_scale_settings_are_errors_that_name_them():
    with pytest.raises(ConfigError, match="shaping_terms"):
        load_env_config("smoke", {"rewards": {"shaping_terms": ["no_such_term"]}})
    with pytest.raises(ConfigError, match="step"):
        load_env_config("smoke", {"rewards": {"shaping_curriculum": {"step": 0.0}}})
    with pytest.raises(ConfigError, match="start"):
        load_env_config("smoke", {"domain_randomization": {"actuators": {"range_curriculum": {"start": 1.5}}}})
