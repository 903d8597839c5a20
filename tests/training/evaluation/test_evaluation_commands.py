"""An evaluation's fixed command is every world's command: the preset's command mixing (a share of zero yaw rates,
of turns in place, of held headings) is training's, and left on it would evaluate some worlds under another command."""

import numpy as np
import pytest

from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.evaluation.protocols import evaluation_env_config, impact_env_config

MIXING = {
    "commands": {"zero_yaw_rate_probability": 0.5, "turn_in_place_probability": 0.5, "heading_hold_probability": 0.5}
}


@pytest.mark.parametrize("command", [(0.0, 0.0, 1.0), (1.0, 0.0, 0.5), (0.5, -0.3, -0.8)])
def test_every_world_gets_the_evaluated_command_under_a_preset_that_mixes_commands(command):
    config = evaluation_env_config(load_env_config("smoke", MIXING), 64, 1.0, command, 0)
    env = Go1MujocoEnv(config)
    try:
        np.testing.assert_array_equal(env.commands, np.tile(np.asarray(command), (64, 1)))
    finally:
        env.close()


def test_the_impact_protocols_command_is_every_trials_command():
    config = impact_env_config(load_env_config("smoke", MIXING), 16, (1.0, 0.0, 0.5), 0, "nominal")
    env = Go1MujocoEnv(config)
    try:
        np.testing.assert_array_equal(env.commands, np.tile([1.0, 0.0, 0.5], (16, 1)))
    finally:
        env.close()
