"""The impact protocol's figures (success, LO, RT, HO) on a synthetic trajectory, and the --lateral-impulse CLI."""

import json
import math

import numpy as np
import pytest

from paloco_drake.metrics import RecoveryTolerances, centred_moving_average, impact_summary, impact_trial_metrics
from training import evaluate
from training.evaluation import protocols

DT = 0.02
HIT = 150  # sample of the hit: t = 3.0 s


def synthetic_trajectory():
    """World 0: pushed 0.2 m sideways at 0.5 m/s for 0.4 s, trunk 5 cm low for 0.6 s; world 1 falls 1 s after."""
    T, N = HIT + 260, 2
    lateral_position = np.zeros((T, N))
    lateral_velocity = np.zeros((T, N))
    steps = np.arange(21)
    lateral_position[HIT : HIT + 21, :] = (0.5 * DT * steps)[:, None]
    lateral_position[HIT + 21 :, :] = 0.2
    lateral_velocity[HIT + 1 : HIT + 21, :] = 0.5  # back within 0.25 m/s from 0.42 s after the hit
    height = np.full((T, N), 0.30)
    height[HIT : HIT + 30, :] = 0.25  # back within 0.03 m from 0.60 s after the hit
    fallen = np.zeros((T, N), dtype=bool)
    fallen[HIT + 50 :, 1] = True
    return lateral_position, lateral_velocity, height, fallen


def test_impact_metrics_on_a_synthetic_trajectory():
    lateral_position, lateral_velocity, height, fallen = synthetic_trajectory()
    no_smoothing = RecoveryTolerances(smoothing=0.0)
    trials = impact_trial_metrics(
        lateral_position, lateral_velocity, height, fallen, np.array([HIT, HIT]), DT, tolerances=no_smoothing
    )
    np.testing.assert_array_equal(trials["success"], [True, False])
    assert trials["lateral_offset"][0] == pytest.approx(0.2)
    assert trials["recovery_time"][0] == pytest.approx(0.60)  # the later of velocity (0.42 s) and height (0.60 s)
    assert trials["height_offset"][0] == pytest.approx(-0.05 * 0.6 / 2.0)  # 0.6 s of -5 cm over the 2 s window
    assert trials["lateral_offset"][1] == pytest.approx(0.2)  # up to its fall
    assert np.isnan(trials["height_offset"][1])  # fell within the 2 s window
    summary = impact_summary(trials)
    assert summary["success_rate"] == 0.5
    assert summary["lateral_offset"] == pytest.approx(0.2)
    assert summary["recovery_time"] == pytest.approx(0.60)
    # The default centred 0.2 s average moves the end of the dip by less than half its width (0.1 s).
    smoothed = impact_trial_metrics(lateral_position, lateral_velocity, height, fallen, np.array([HIT, HIT]), DT)
    assert 0.50 <= smoothed["recovery_time"][0] <= 0.70


def test_the_offset_splits_into_a_slide_in_the_trunk_frame_and_a_heading_change():
    lateral_position, lateral_velocity, height, fallen = synthetic_trajectory()
    T = lateral_position.shape[0]
    heading = np.zeros((T, 2))
    # World 0 turns 0.3 rad toward the push over 0.5 s and walks on at it; world 1 turns 0.2 rad away and falls 1 s
    # after the hit, at 0.1 rad back from there.
    ramp = np.minimum(np.arange(T - HIT), 25) / 25.0
    heading[HIT:, 0] = 0.3 * ramp
    heading[HIT:, 1] = -0.2 * ramp
    heading[HIT + 40 :, 1] = -0.1
    # From just below +pi across to -pi: a change of 0.3 rad, not 0.3 - 2 pi.
    wrapped = math.remainder(np.pi - 0.1 + 0.3, 2 * np.pi)
    trials = impact_trial_metrics(
        lateral_position, lateral_velocity, height, fallen, np.array([HIT, HIT]), DT, heading=heading
    )
    assert trials["lateral_slide"][0] == pytest.approx(0.2)  # 0.5 m/s for 0.4 s in its own frame
    assert trials["heading_change"][0] == pytest.approx(0.3)
    assert trials["heading_change"][1] == pytest.approx(-0.1)  # its last upright sample, not its largest turn
    heading[:, 0] += np.pi - 0.1 - heading[HIT, 0]
    heading[HIT + 25 :, 0] = wrapped
    crossing = impact_trial_metrics(
        lateral_position, lateral_velocity, height, fallen, np.array([HIT, HIT]), DT, heading=heading
    )
    assert crossing["heading_change"][0] == pytest.approx(0.3)
    summary = impact_summary(trials)
    assert summary["lateral_slide"] == pytest.approx(0.2) and summary["heading_change"] == pytest.approx(0.3)
    # Without a heading there is no heading change to report.
    assert "heading_change" not in impact_trial_metrics(
        lateral_position, lateral_velocity, height, fallen, np.array([HIT, HIT]), DT
    )


def test_a_robot_that_never_settles_has_no_recovery_time():
    lateral_position, lateral_velocity, height, fallen = synthetic_trajectory()
    lateral_velocity[HIT + 1 :, 0] = 0.5  # keeps drifting sideways
    trials = impact_trial_metrics(lateral_position, lateral_velocity, height, fallen, np.array([HIT, HIT]), DT)
    assert trials["success"][0] and np.isnan(trials["recovery_time"][0])


def test_centred_moving_average():
    values = np.array([0.0, 0.0, 3.0, 0.0, 0.0])[:, None]
    np.testing.assert_allclose(centred_moving_average(values, 3)[:, 0], [0.0, 1.0, 1.0, 1.0, 0.0])
    np.testing.assert_allclose(centred_moving_average(values, 0), values)


@pytest.mark.slow
def test_lateral_impulse_cli_reports_the_protocol_figures(capsys):
    arguments = ["--policy", "paloco_teacher", "--preset", "smoke", "--lateral-impulse", "16.6", "--trials", "2"]
    assert evaluate.main([*arguments, "--json"]) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("success_rate", "lateral_offset", "recovery_time", "height_offset"):
        assert key in figures
    assert figures["pulse_force"] == pytest.approx(166.0)
    assert len(figures["per_trial"]) == 2
    assert all(3.0 <= trial["hit_time"] < 4.0 for trial in figures["per_trial"])
    # A pulse along +y of a robot facing +x moves it to +y: the offset is measured along the push.
    assert all(trial["lateral_offset"] > 0.05 for trial in figures["per_trial"] if trial["success"])


def test_json_output_is_strict_json_with_undefined_figures_as_null():
    figures = {"recovery_time": float("nan"), "per_trial": [{"recovery_time": float("inf"), "success": False}], "n": 2}

    def reject(constant: str) -> None:
        raise ValueError(f"{constant} is not JSON")

    parsed = json.loads(protocols.json_line(figures), parse_constant=reject)
    assert parsed == {"recovery_time": None, "per_trial": [{"recovery_time": None, "success": False}], "n": 2}
