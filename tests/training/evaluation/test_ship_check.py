"""The ship check: the suite's targets for `paloco` from hand-made suite files, bad input as one-line errors before any
run, and a student that stands still refused."""

import copy
import json

import pytest
import torch

from paloco_drake.policies import (
    DEPLOYABLE_POLICIES,
    load_policy,
    read_policy_payload,
    save_policy,
    shipped_policy_path,
)
from training.evaluation import ship_check
from training.evaluation.regressions import SUITE_CASES, SuiteFilesError, read_suite_files, suite_failures

PASSING_SUITE = {
    "flat": {"policy": "cand.pt", "mean_forward_velocity": 0.93},
    "flat_damping_2_friction_0_2": {"policy": "cand.pt", "survival_rate": 1.0, "mean_forward_velocity": 0.92},
    "drake_stairs_5cm_heading": {
        "policy": "cand.pt",
        "hold_heading": True,
        "step_height": 0.05,
        "trials": 10,
        "reached_top_rate": 0.9,
    },
}


def changed(case: str, key: str, value) -> dict:
    suite = copy.deepcopy(PASSING_SUITE)
    suite[case][key] = value
    return suite


def write_suite(folder, suite, name="paloco"):
    for case, figures in suite.items():
        (folder / f"{name}_eval_{case}.json").write_text(json.dumps(figures))


def test_a_suite_that_meets_every_target_passes():
    assert suite_failures(PASSING_SUITE) == []


@pytest.mark.parametrize(
    "suite, expected",
    [
        (changed("flat_damping_2_friction_0_2", "survival_rate", 0.94), ["damped joints: survival 0.94"]),
        (changed("flat_damping_2_friction_0_2", "mean_forward_velocity", 0.84), ["damped joints: 0.840 m/s"]),
        (changed("flat", "mean_forward_velocity", 1.03), ["damped joints: 89.3% of the flat speed 1.030 m/s"]),
        (changed("drake_stairs_5cm_heading", "reached_top_rate", 0.8), ["Drake 5 cm stairs, heading held: 8 of 10"]),
        # What the suite writes where nothing was left to measure (json_line's null), and a NaN: failed bounds.
        (changed("flat_damping_2_friction_0_2", "survival_rate", None), ["damped joints: survival None"]),
        (changed("flat_damping_2_friction_0_2", "survival_rate", float("nan")), ["damped joints: survival nan"]),
        (
            changed("flat_damping_2_friction_0_2", "mean_forward_velocity", None),
            ["damped joints: None m/s", "damped joints: - of the flat speed 0.930 m/s"],
        ),
        (changed("flat", "mean_forward_velocity", 0.0), ["damped joints: - of the flat speed 0.000 m/s"]),
        (changed("drake_stairs_5cm_heading", "reached_top_rate", None), ["Drake 5 cm stairs, heading held: None of"]),
    ],
    ids=[
        "damped_survival",
        "damped_speed",
        "damped_share",
        "stairs",
        "null",
        "nan",
        "null_speed",
        "zero_flat",
        "null_top",
    ],
)
def test_each_target_fails_on_its_own(suite, expected):
    failures = suite_failures(suite)
    assert len(failures) == len(expected), failures
    assert all(failure.startswith(start) for failure, start in zip(failures, expected)), failures


def test_the_share_is_measured_against_the_flat_speed():
    # The replication's PA-LOCO seed 0: fast enough on damped joints (0.888 m/s) but 87.7 % of its flat speed.
    suite = changed("flat", "mean_forward_velocity", 1.012)
    suite["flat_damping_2_friction_0_2"]["mean_forward_velocity"] = 0.888
    assert suite_failures(suite) == ["damped joints: 87.7% of the flat speed 1.012 m/s (at least 90%)"]


def test_the_suite_files_are_read_by_name_for_their_own_policy(tmp_path):
    write_suite(tmp_path, PASSING_SUITE)
    assert read_suite_files(tmp_path, "paloco", "cand.pt") == PASSING_SUITE
    assert set(SUITE_CASES) == set(PASSING_SUITE)


@pytest.mark.parametrize(
    "suite, policy, expected",
    [
        (PASSING_SUITE, "other.pt", "holds the figures of 'cand.pt', not of 'other.pt'"),
        (changed("drake_stairs_5cm_heading", "hold_heading", False), "cand.pt", "not of 5 cm stairs with the heading"),
        (changed("drake_stairs_5cm_heading", "step_height", 0.03), "cand.pt", "not of 5 cm stairs with the heading"),
        (changed("drake_stairs_5cm_heading", "trials", "10"), "cand.pt", "trials '10' is no count"),
        ({**PASSING_SUITE, "flat": {"policy": "cand.pt"}}, "cand.pt", "paloco_eval_flat.json' has no mean_forward"),
    ],
    ids=["another_policy", "open_loop_stairs", "3cm_stairs", "trials", "missing_figure"],
)
def test_suite_files_that_cannot_be_judged_are_refused(tmp_path, suite, policy, expected):
    write_suite(tmp_path, suite)
    with pytest.raises(SuiteFilesError, match=expected):
        read_suite_files(tmp_path, "paloco", policy)


def test_a_missing_or_broken_suite_file_is_named(tmp_path):
    write_suite(tmp_path, PASSING_SUITE)
    (tmp_path / "paloco_eval_flat.json").write_text("{not json")
    with pytest.raises(SuiteFilesError, match="paloco_eval_flat.json: not a suite case's figures"):
        read_suite_files(tmp_path, "paloco", "cand.pt")
    (tmp_path / "paloco_eval_drake_stairs_5cm_heading.json").unlink()
    (tmp_path / "paloco_eval_flat.json").write_text(json.dumps(PASSING_SUITE["flat"]))
    with pytest.raises(SuiteFilesError, match="paloco_eval_drake_stairs_5cm_heading.json' does not exist"):
        read_suite_files(tmp_path, "paloco", "cand.pt")


def test_the_names_are_the_deployable_policies():
    assert ship_check.DEPLOYABLE_NAMES == DEPLOYABLE_POLICIES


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
        (["--policy", "paloco_teacher", "--name", "mefa"], "cannot ship as mefa: a teacher"),
        (["--policy", "mefa", "--name", "paloco", "--suite", "."], "paloco_eval_flat.json' does not exist"),
        (["--policy", "paloco", "--name", "mefa"], "mefa is a student, and this is a ResidualPolicy"),
        (["--policy", "default_pose", "--name", "robust"], "robust is a student, and this is a"),
    ],
    ids=["missing_file", "teacher", "suite_files_missing", "residual_as_student", "not_a_student"],
)
def test_what_cannot_be_checked_is_a_one_line_error_before_any_run(argv, expected, capsys):
    assert ship_check.main(argv) == 2
    message = capsys.readouterr().err.strip().splitlines()
    assert len(message) == 1 and expected in message[0], message


def test_a_student_cannot_ship_as_paloco(tmp_path, capsys):
    write_suite(tmp_path, {case: {**figures, "policy": "mefa"} for case, figures in PASSING_SUITE.items()})
    assert ship_check.main(["--policy", "mefa", "--name", "paloco", "--suite", str(tmp_path)]) == 2
    assert "paloco is a residual policy (a student with R), and this is a StudentPolicy" in capsys.readouterr().err


@pytest.mark.slow
def test_a_student_that_stands_still_may_not_ship(tmp_path, capsys):
    # The shipped Robust student with its last layer zeroed: its action is 0, so it holds the default pose.
    student = load_policy("robust")
    with torch.no_grad():
        student.actor[-1].weight.zero_()
        student.actor[-1].bias.zero_()
    path = tmp_path / "standing.pt"
    save_policy(student, "student", read_policy_payload(shipped_policy_path("robust"))["kwargs"], path)
    assert ship_check.main(["--policy", str(path), "--name", "robust"]) == 1
    out = capsys.readouterr().out
    for check in ("walk", "damped_walk", "drake_kick"):
        assert f"{check}: FAILED" in out, out
    assert out.strip().endswith(f"{path} may not ship as robust")
