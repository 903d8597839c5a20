"""The evaluation Diagram in closed loop: the default-pose controller (q* = q_default) and the shipped paloco policy."""

from dataclasses import replace

import numpy as np
import pytest

from paloco_drake.evaluation import build_evaluation_diagram, run_scenario
from paloco_drake.models.go1 import constants
from paloco_drake.policies import load_policy
from paloco_drake.scenarios import lateral_kick_window, make_scenario


@pytest.fixture(scope="module")
def standing_log():
    scenario = make_scenario("stand", duration=5.0)
    return run_scenario(build_evaluation_diagram(scenario, load_policy("default_pose")), scenario)


def test_default_controller_keeps_the_go1_standing(standing_log):
    assert standing_log.time[-1] == pytest.approx(5.0)
    height_error = np.abs(standing_log.trunk_height - constants.NOMINAL_TRUNK_HEIGHT)
    assert height_error.max() <= 0.03
    assert not standing_log.fell
    assert np.all(standing_log.foot_contact[-100:] == 1.0)
    # At rest at the end, and still where it started.
    assert np.abs(standing_log.v_WB_W[-50:]).max() < 0.01
    assert np.linalg.norm(standing_log.p_WB[-1, :2] - standing_log.p_WB[0, :2]) < 0.02


def test_a_lateral_impulse_moves_the_trunk_to_its_left():
    base = make_scenario("stand", duration=3.0)
    kicked = replace(base, force_windows=(lateral_kick_window(impulse=8.0, start=1.0),))
    log = run_scenario(build_evaluation_diagram(kicked, load_policy("default_pose")), kicked)
    before = log.time < 1.0
    after = (log.time > 1.1) & (log.time < 1.5)
    y_before = log.p_WB[before, 1][-1]
    assert np.abs(log.v_WB_W[before, 1]).max() < 0.01  # no sideways motion before the kick
    # The robot faces +x, so its left is world +y: it is pushed that way, and not backwards or forwards much.
    assert log.v_WB_W[after, 1].max() > 0.2
    assert log.p_WB[after, 1].max() - y_before > 0.01
    assert np.abs(log.p_WB[after, 0] - log.p_WB[before, 0][-1]).max() < log.p_WB[after, 1].max() - y_before
    # 8 N s over 0.1 s along the trunk's +y, which is world +y up to the trunk's small tilt.
    force_during_kick = log.force_W[(log.time >= 1.0) & (log.time < 1.1)]
    np.testing.assert_allclose(np.linalg.norm(force_during_kick, axis=1), 80.0, rtol=1e-9)
    assert force_during_kick[:, 1].min() > 79.5
    assert not log.fell


# The shipped policies' walk-and-kick regressions, judged over the whole window: tests/test_drake_regressions.py.
