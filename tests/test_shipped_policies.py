"""Behaviour regression tests of the shipped policies: they fail loudly when a change breaks the robot.

Each evaluation is short (a few worlds, a few seconds of MuJoCo) so that the suite stays fast; the
full figures of the closing notes come from ``python -m training.evaluate`` (see policies/README.md).
"""

import pytest
import torch
from broken_policies import Crouch, LateCollapse, Slow, Turn

from paloco_drake.policies import DEFAULT_POLICY, DEPLOYABLE_POLICIES, SHIPPED_POLICIES, load_policy
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from training.env.config import load_env_config
from training.evaluation.protocols import evaluate, evaluation_env_config
from training.evaluation.regressions import (
    damped_walking_failures,
    hit_failures,
    hits,
    walk,
    walk_on_damped_joints,
    walking_failures,
)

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


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED_TEACHERS + DEPLOYABLE_POLICIES)
def test_shipped_policy_walks_forward_at_one_metre_per_second(name):
    assert walking_failures(walk(load_policy(name))) == []


@pytest.mark.slow
@pytest.mark.parametrize(
    "broken, expected_failure",
    [
        # Legs give way at 5.6 s of 6 s: no world's trunk touches the ground and the mean speed and height stay
        # within the old test's bounds; the trunk's drop to 0.26 m does not.
        (lambda: LateCollapse(load_policy("paloco"), collapse_after_s=5.6), "trunk below 0.30 m (crouch or collapse)"),
        (lambda: Crouch(load_policy("paloco"), knee_bend_rad=0.35), "trunk below 0.30 m (crouch or collapse)"),
        (lambda: Turn(load_policy("paloco"), yaw_rate=0.8), "turns (|yaw rate| > 0.15 rad/s)"),
        (lambda: load_policy("default_pose"), "final-second speed off 1 m/s"),
    ],
    ids=["late_collapse", "crouch", "turn", "stand_still"],
)
def test_the_walking_check_fails_for_a_broken_policy(broken, expected_failure):
    assert expected_failure in walking_failures(walk(broken()))


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED_TEACHERS + DEPLOYABLE_POLICIES)
def test_shipped_policy_walks_on_damped_joints(name):
    assert damped_walking_failures(walk_on_damped_joints(load_policy(name))) == []


@pytest.mark.slow
@pytest.mark.parametrize(
    "broken, expected_failure",
    [
        (lambda: Slow(load_policy("paloco"), forward_velocity=0.6), "mean speed outside [0.70, 1.30] m/s"),
        (lambda: LateCollapse(load_policy("paloco"), collapse_after_s=5.6), "trunk below 0.30 m (crouch or collapse)"),
        (lambda: load_policy("default_pose"), "final-second speed below 0.70 m/s"),
    ],
    ids=["slow", "late_collapse", "stand_still"],
)
def test_the_damped_walking_check_fails_for_a_broken_policy(broken, expected_failure):
    assert expected_failure in damped_walking_failures(walk_on_damped_joints(broken()))


@pytest.mark.slow
def test_the_paloco_teacher_resists_a_lateral_force():
    config = evaluation_env_config(
        load_env_config("cpu"), num_envs=16, duration=8.0, command=(1.0, 0.0, 0.0), seed=6, force_window=(3.0, 6.0)
    )
    figures = evaluate(load_policy("paloco_teacher"), config, settle=2.0, constant_force=(0.0, 30.0, 0.0))
    assert figures["survival_rate"] >= 0.8


@pytest.mark.slow
def test_paloco_recovers_from_a_lateral_hit_in_mujoco():
    assert hit_failures(hits(load_policy("paloco"))) == []


def test_the_hit_check_fails_below_its_success_rate():
    assert hit_failures({"success_rate": 0.8}) == []
    assert hit_failures({"success_rate": 0.75}) == ["survived 0.75 of the 16.6 N s hits (at least 0.8)"]
