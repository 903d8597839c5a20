"""Behaviour regression tests of the shipped policies: they fail loudly when a change breaks the robot.

Each evaluation is short (a few worlds, a few seconds of MuJoCo) so that the suite stays fast; the
full figures of the closing notes come from ``python -m training.evaluate`` (see policies/README.md).
"""

import pytest
import torch

from paloco_drake.policies import DEFAULT_POLICY, DEPLOYABLE_POLICIES, SHIPPED_POLICIES, load_policy
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from training.env.config import load_env_config
from training.evaluation.protocols import evaluate, evaluate_impacts, evaluation_env_config, impact_env_config

SHIPPED_TEACHERS = ("paloco_teacher", "sefa_teacher", "robust_teacher")


def test_the_teachers_and_the_four_deployable_policies_ship_and_paloco_is_the_default():
    assert set(SHIPPED_TEACHERS + DEPLOYABLE_POLICIES) <= set(SHIPPED_POLICIES)
    assert DEFAULT_POLICY == "paloco"
    assert type(load_policy("paloco")) is ResidualPolicy
    for name in ("mefa", "sefa", "robust"):
        assert type(load_policy(name)) is StudentPolicy


def test_paloco_is_mefa_plus_a_residual():
    paloco, mefa = load_policy("paloco"), load_policy("mefa")
    for name, tensor in mefa.state_dict().items():
        torch.testing.assert_close(paloco.student.state_dict()[name], tensor, rtol=0, atol=0)


@pytest.mark.parametrize("name", SHIPPED_TEACHERS + DEPLOYABLE_POLICIES)
def test_shipped_policy_walks_forward_at_one_metre_per_second(name):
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


def test_paloco_recovers_from_a_lateral_hit_in_mujoco():
    config = impact_env_config(load_env_config("cpu"), trials=16, command=(1.0, 0.0, 0.0), seed=7)
    figures = evaluate_impacts(load_policy("paloco"), config, impulse=16.6, seed=7, show_progress=False)
    assert figures["success_rate"] >= 0.8
