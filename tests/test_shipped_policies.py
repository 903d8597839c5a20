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
from training.evaluation.protocols import (
    evaluate,
    evaluate_impacts,
    evaluation_env_config,
    impact_env_config,
    with_joint_losses,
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


WALK_COMMAND = (1.0, 0.0, 0.0)


def _walk_config():
    return evaluation_env_config(load_env_config("cpu"), num_envs=16, duration=6.0, command=WALK_COMMAND, seed=5)


def _walk(policy) -> dict:
    """16 worlds, 6 s at 1 m/s on flat ground (figures after 2 s)."""
    return evaluate(policy, _walk_config(), settle=2.0)


def walking_failures(figures: dict) -> list[str]:
    """What is wrong with a 1 m/s walk, judged over the whole window (empty: it walks). A NaN figure (no world
    left to measure) fails its bound, as every comparison with NaN is false."""
    checks = {
        "a world fell": figures["survival_rate"] == 1.0,
        "mean speed off 1 m/s": abs(figures["mean_forward_velocity"] - 1.0) < 0.2,
        "final-second speed off 1 m/s": abs(figures["final_second_forward_velocity"] - 1.0) < 0.2,
        "trunk below 0.30 m (crouch or collapse)": figures["lowest_trunk_height"] >= 0.30,
        "turns (|yaw rate| > 0.15 rad/s)": abs(figures["mean_yaw_rate"]) <= 0.15,
        "drifts sideways more than 2.5 m": figures["max_lateral_drift"] <= 2.5,
        "a foot's duty factor outside [0.25, 0.85]": all(0.25 <= duty <= 0.85 for duty in figures["duty_factor"]),
    }
    return [failure for failure, passed in checks.items() if not passed]


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED_TEACHERS + DEPLOYABLE_POLICIES)
def test_shipped_policy_walks_forward_at_one_metre_per_second(name):
    assert walking_failures(_walk(load_policy(name))) == []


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
    assert expected_failure in walking_failures(_walk(broken()))


DAMPED_JOINT_DAMPING = 2.0
"""N m s/rad on every thigh and calf joint (abduction: the randomization's factor of it), as published Go1 models."""
DAMPED_JOINT_FRICTION = 0.2
"""N m of dry friction on every joint."""


def _walk_on_damped_joints(policy) -> dict:
    """As _walk, on joints with damping and dry friction (the suite's flat_damping_2_friction_0_2 case)."""
    config = with_joint_losses(_walk_config(), DAMPED_JOINT_DAMPING, DAMPED_JOINT_FRICTION)
    return evaluate(policy, config, settle=2.0)


def damped_walking_failures(figures: dict) -> list[str]:
    """What is wrong with a 1 m/s walk on damped joints (empty: it walks). The speed bound is below the issue's
    0.85 m/s target for `paloco` (a figure of the suite's 128 worlds over 20 s, not of this short run) and above the
    0.60 m/s the generation-1 policies made here; the upper bound allows the SEFA student's overshoot."""
    speed = figures["mean_forward_velocity"]
    checks = {
        "a world fell": figures["survival_rate"] == 1.0,
        "mean speed outside [0.70, 1.30] m/s": 0.70 <= speed <= 1.30,
        "final-second speed below 0.70 m/s": figures["final_second_forward_velocity"] >= 0.70,
        "trunk below 0.30 m (crouch or collapse)": figures["lowest_trunk_height"] >= 0.30,
        "turns (|yaw rate| > 0.15 rad/s)": abs(figures["mean_yaw_rate"]) <= 0.15,
    }
    return [failure for failure, passed in checks.items() if not passed]


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED_TEACHERS + DEPLOYABLE_POLICIES)
def test_shipped_policy_walks_on_damped_joints(name):
    assert damped_walking_failures(_walk_on_damped_joints(load_policy(name))) == []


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
    assert expected_failure in damped_walking_failures(_walk_on_damped_joints(broken()))


@pytest.mark.slow
def test_the_paloco_teacher_resists_a_lateral_force():
    config = evaluation_env_config(
        load_env_config("cpu"), num_envs=16, duration=8.0, command=(1.0, 0.0, 0.0), seed=6, force_window=(3.0, 6.0)
    )
    figures = evaluate(load_policy("paloco_teacher"), config, settle=2.0, constant_force=(0.0, 30.0, 0.0))
    assert figures["survival_rate"] >= 0.8


@pytest.mark.slow
def test_paloco_recovers_from_a_lateral_hit_in_mujoco():
    config = impact_env_config(load_env_config("cpu"), trials=16, command=(1.0, 0.0, 0.0), seed=7)
    figures = evaluate_impacts(load_policy("paloco"), config, impulse=16.6, seed=7, show_progress=False)
    assert figures["success_rate"] >= 0.8
