"""Behaviour regression tests of the shipped policies: they fail loudly when a change breaks the robot.

Each evaluation is short (a few worlds, a few seconds of MuJoCo) so that the suite stays fast; the
full figures of the closing notes come from ``python -m training.evaluate`` (see policies/README.md).
"""

import pytest

from paloco_drake.policies import SHIPPED_POLICIES, load_policy
from training.config import load_env_config
from training.evaluate import evaluate, evaluation_env_config

SHIPPED_TEACHERS = [name for name in ("paloco_teacher", "sefa_teacher", "robust_teacher") if name in SHIPPED_POLICIES]


def test_the_paloco_teacher_ships():
    assert "paloco_teacher" in SHIPPED_POLICIES


@pytest.mark.parametrize("name", SHIPPED_TEACHERS)
def test_shipped_teacher_walks_forward_at_one_metre_per_second(name):
    config = evaluation_env_config(load_env_config("cpu"), num_envs=16, duration=6.0, command=(1.0, 0.0, 0.0), seed=5)
    figures = evaluate(load_policy(name), config, settle=2.0)
    assert figures["survival_rate"] >= 0.9
    assert abs(figures["mean_forward_velocity"] - 1.0) < 0.2
    assert figures["mean_trunk_height"] >= 0.24
    assert all(0.25 <= duty <= 0.85 for duty in figures["duty_factor"])


def test_the_paloco_teacher_resists_a_lateral_force():
    config = evaluation_env_config(
        load_env_config("cpu"), num_envs=16, duration=8.0, command=(1.0, 0.0, 0.0), seed=6, force_window=(3.0, 6.0)
    )
    figures = evaluate(load_policy("paloco_teacher"), config, settle=2.0, constant_force=(0.0, 30.0, 0.0))
    assert figures["survival_rate"] >= 0.8


def test_the_walking_check_fails_for_a_policy_that_does_not_walk():
    config = evaluation_env_config(load_env_config("cpu"), num_envs=8, duration=4.0, command=(1.0, 0.0, 0.0), seed=5)
    figures = evaluate(load_policy("default_pose"), config, settle=2.0)
    assert abs(figures["mean_forward_velocity"] - 1.0) > 0.5
