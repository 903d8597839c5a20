"""Behaviour regressions of the shipped deployable policies in Drake, judged over the whole window
(``paloco_drake.regressions``: each policy walks 10 s at 1 m/s and takes the 16.6 N s kick at t = 4 s). The checker
is shown to fail for a policy that stands still, one that collapses in the last second, and one that turns.
"""

import pytest
from broken_policies import LateCollapse, Turn

from paloco_drake.policies import DEPLOYABLE_POLICIES, load_policy
from paloco_drake.regressions import DURATION, kick_regression_failures, kick_run


@pytest.mark.parametrize("policy", DEPLOYABLE_POLICIES)
def test_each_shipped_policy_walks_and_survives_the_kick(policy):
    assert kick_regression_failures(kick_run(policy)) == []


@pytest.mark.parametrize(
    "broken, expected",
    [
        (lambda: load_policy("default_pose"), "walked at"),
        (lambda: LateCollapse(load_policy("paloco"), collapse_after_s=DURATION - 1.0), "crouched"),
        (lambda: Turn(load_policy("paloco"), yaw_rate=0.6), "turned at"),
    ],
    ids=["stands_still", "collapses_in_the_last_second", "turns"],
)
def test_the_regression_check_fails_for_a_broken_policy(broken, expected):
    failures = kick_regression_failures(kick_run(broken()))
    assert any(expected in failure for failure in failures), failures
