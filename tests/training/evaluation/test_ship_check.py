"""The ship check: the suite's targets for `paloco` from hand-made suite files, bad input as one-line errors, and a
policy that stands still refused."""

import copy
import json

import pytest

from training.evaluation import ship_check
from training.evaluation.regressions import SUITE_CASES, SuiteFilesMissing, read_suite_files, suite_failures

PASSING_SUITE = {
    "flat": {"mean_forward_velocity": 0.93},
    "flat_damping_2_friction_0_2": {"survival_rate": 1.0, "mean_forward_velocity": 0.92},
    "drake_stairs_5cm_heading": {"hold_heading": True, "step_height": 0.05, "trials": 10, "reached_top_rate": 0.9},
}


def changed(case: str, key: str, value) -> dict:
    suite = copy.deepcopy(PASSING_SUITE)
    suite[case][key] = value
    return suite


def test_a_suite_that_meets_every_target_passes():
    assert suite_failures(PASSING_SUITE) == []


@pytest.mark.parametrize(
    "suite, expected",
    [
        (changed("flat_damping_2_friction_0_2", "survival_rate", 0.94), "damped joints: survival 0.94"),
        (changed("flat_damping_2_friction_0_2", "mean_forward_velocity", 0.84), "damped joints: 0.840 m/s"),
        (changed("flat", "mean_forward_velocity", 1.03), "damped joints: 89.3% of the flat speed"),
        (changed("drake_stairs_5cm_heading", "reached_top_rate", 0.8), "Drake 5 cm stairs, heading held: 8 of 10"),
        (changed("flat_damping_2_friction_0_2", "survival_rate", float("nan")), "damped joints: survival nan"),
    ],
    ids=["damped_survival", "damped_speed", "damped_share", "stairs", "nan"],
)
def test_each_target_fails_on_its_own(suite, expected):
    failures = suite_failures(suite)
    assert len(failures) == 1 and failures[0].startswith(expected), failures


def test_the_share_is_measured_against_the_flat_speed():
    # The replication's PA-LOCO seed 0: fast enough on damped joints (0.888 m/s) but 87.7 % of its flat speed.
    suite = changed("flat", "mean_forward_velocity", 1.012)
    suite["flat_damping_2_friction_0_2"]["mean_forward_velocity"] = 0.888
    assert suite_failures(suite) == ["damped joints: 87.7% of the flat speed 1.012 m/s (at least 90%)"]


def test_stairs_of_another_kind_are_refused():
    with pytest.raises(ValueError, match="not of 5 cm stairs with the heading held"):
        suite_failures(changed("drake_stairs_5cm_heading", "hold_heading", False))


def test_the_suite_files_are_read_by_name_and_a_missing_one_is_named(tmp_path):
    for case, figures in PASSING_SUITE.items():
        (tmp_path / f"paloco_eval_{case}.json").write_text(json.dumps(figures))
    assert read_suite_files(tmp_path, "paloco") == PASSING_SUITE
    (tmp_path / "paloco_eval_drake_stairs_5cm_heading.json").unlink()
    with pytest.raises(SuiteFilesMissing, match="paloco_eval_drake_stairs_5cm_heading.json"):
        read_suite_files(tmp_path, "paloco")
    assert set(SUITE_CASES) == set(PASSING_SUITE)


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--policy", "paloco", "--name", "paloco"], "--name paloco needs --suite DIR"),
        (["--policy", "mefa", "--name", "teacher"], "argument --name: invalid choice: 'teacher'"),
        (["--policy", "mefa", "--name", "mefa", "--suite", "no/such/folder"], "is not a folder"),
    ],
)
def test_bad_arguments_are_one_line_errors(argv, expected, capsys):
    with pytest.raises(SystemExit) as stop:
        ship_check.main(argv)
    assert stop.value.code == 2
    message = capsys.readouterr().err.strip().splitlines()
    assert len(message) == 1 and expected in message[0], message


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--policy", "no_such.pt", "--name", "mefa"], "no_such.pt"),
        (["--policy", "paloco_teacher", "--name", "mefa"], "cannot ship as a deployable policy: a teacher"),
        (["--policy", "mefa", "--name", "paloco", "--suite", "."], "paloco_eval_flat.json"),
    ],
    ids=["missing_file", "teacher", "suite_files_missing"],
)
def test_what_cannot_be_checked_is_a_one_line_error_before_any_run(argv, expected, capsys):
    assert ship_check.main(argv) == 2
    message = capsys.readouterr().err.strip().splitlines()
    assert len(message) == 1 and expected in message[0], message


@pytest.mark.slow
def test_a_policy_that_stands_still_may_not_ship(capsys):
    assert ship_check.main(["--policy", "default_pose", "--name", "robust"]) == 1
    out = capsys.readouterr().out
    for check in ("walk", "damped_walk", "drake_kick"):
        assert f"{check}: FAILED" in out, out
    assert out.strip().endswith("default_pose may not ship as robust")
