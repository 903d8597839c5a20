"""training.evaluation.table: the suite's files as one markdown table, a cell per case and policy."""

import json

import pytest

from training.evaluation import table


def write(folder, name, case, figures):
    (folder / f"{name}_eval_{case}.json").write_text(json.dumps(figures) + "\n")


def test_cells_are_read_from_each_policys_files_and_a_missing_case_is_a_dash(tmp_path, capsys):
    walk = {
        "survival_rate": 0.984,
        "mean_forward_velocity": 0.9512,
        "mean_yaw_rate": -0.0123,
        "mean_foot_slip_speed": 0.05,
        "lowest_trunk_height": 0.3612,
        "duty_factor": [0.45, 0.46, 0.5, 0.51],
    }
    write(tmp_path, "a", "flat", walk)
    write(tmp_path, "b", "flat", {**walk, "survival_rate": 0.5, "mean_abs_world_yaw_rate": 0.0312})
    trials = [
        {"fell": False, "reached_top": True},
        {"fell": False, "reached_top": False},  # beside the platform
        {"fell": True, "reached_top": False},
    ]
    stairs = {"per_trial": trials, "mean_forward_velocity": 0.81, "reached_top_rate": 1 / 3}
    write(tmp_path, "a", "drake_stairs_5cm", stairs)
    assert table.main([f"A={tmp_path / 'a'}", f"B={tmp_path / 'b'}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| case | A | B |"
    rows = {line.split(" | ")[0][2:]: line.split(" | ")[1:] for line in lines[2:]}
    assert set(rows) == {"flat", "drake_stairs_5cm"}  # no column has the other cases
    assert rows["flat"][0].startswith("98 %, 0.951 m/s, yaw -0.012; slip 0.050, lowest 0.361 m")
    assert rows["flat"][1].startswith("50 %, 0.951 m/s, yaw -0.012 (per world 0.031); slip")
    assert rows["drake_stairs_5cm"] == ["1/3 top, 2/3 upright, 0.81 m/s", "- |"]


def test_a_column_without_files_is_a_one_line_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        table.main([f"A={tmp_path / 'none'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "no " in err and "_eval_*.json files" in err and len(err.strip().splitlines()) == 1


def test_a_file_that_is_not_a_cases_figures_is_named_in_one_line(tmp_path, capsys):
    (tmp_path / "a_eval_flat.json").write_text("not json\n")
    with pytest.raises(SystemExit) as exit_:
        table.main([f"A={tmp_path / 'a'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "a_eval_flat.json: not a suite case's figures" in err and len(err.strip().splitlines()) == 1


def test_a_case_table_has_a_row_per_figure_and_a_dash_for_a_figure_a_file_predates(tmp_path, capsys):
    walk = {
        "survival_rate": 0.984,
        "mean_forward_velocity": 0.9512,
        "mean_lateral_velocity": -0.0041,
        "mean_yaw_rate": -0.0123,
        "mean_abs_world_yaw_rate": 0.0312,
        "mean_trunk_height": 0.3777,
        "lowest_trunk_height": 0.3612,
        "mean_foot_slip_speed": 0.05,
        "duty_factor": [0.45, 0.46, 0.5, 0.51],
    }
    write(tmp_path, "new", "flat", walk)
    older = {key: value for key, value in walk.items() if key not in ("mean_abs_world_yaw_rate", "lowest_trunk_height")}
    write(tmp_path, "old", "flat", {**older, "survival_rate": 0.5})
    write(tmp_path, "none", "impact_16_6", {"success_rate": 1.0})  # a column without this case
    columns = [f"N={tmp_path / 'new'}", f"O={tmp_path / 'old'}", f"X={tmp_path / 'none'}"]
    assert table.main(["--case", "flat", *columns]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| flat | N | O | X |"
    rows = {line.split(" | ")[0][2:]: line.split(" | ")[1:] for line in lines[2:]}
    assert rows["survival"] == ["98 %", "50 %", "- |"]
    assert rows["forward velocity (m/s)"][:2] == ["0.951", "0.951"]
    assert rows["lateral velocity (m/s)"][0] == "-0.004"
    assert rows["yaw rate per world, mean of abs (rad/s)"][:2] == ["0.031", "-"]
    assert rows["mean trunk height (m)"][:2] == ["0.378", "0.378"]
    assert rows["lowest trunk height (m)"][:2] == ["0.361", "-"]
    assert rows["duty FR, FL, RR, RL"][0] == "0.45, 0.46, 0.50, 0.51"


def test_a_drake_case_table_counts_the_trials_at_the_top_and_upright(tmp_path, capsys):
    trials = [
        {"fell": False, "reached_top": True},
        {"fell": False, "reached_top": False},
        {"fell": True, "reached_top": False},
    ]
    write(tmp_path, "a", "drake_stairs_5cm", {"per_trial": trials, "mean_forward_velocity": 0.814})
    assert table.main(["--case", "drake_stairs_5cm", f"A={tmp_path / 'a'}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2:] == ["| reached the top | 1/3 |", "| upright | 2/3 |", "| forward velocity (m/s) | 0.81 |"]


def test_a_figure_a_suite_could_not_measure_is_a_dash_not_a_number(tmp_path, capsys):
    # No trial recovered: the suite writes RT and LO as null (strict JSON has no NaN).
    write(
        tmp_path,
        "a",
        "impact_35",
        {"success_rate": 0.0, "lateral_offset": None, "recovery_time": float("nan"), "height_offset": -0.0312},
    )
    assert table.main(["--case", "impact_35", f"A={tmp_path / 'a'}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2:] == ["| SR | 0 % |", "| LO (m) | - |", "| RT (s) | - |", "| HO (m) | -0.031 |"]


def test_a_case_no_column_has_is_a_one_line_error(tmp_path, capsys):
    write(tmp_path, "a", "flat", {"survival_rate": 1.0})
    with pytest.raises(SystemExit) as exit_:
        table.main(["--case", "impact_35", f"A={tmp_path / 'a'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--case impact_35: no column has a file for it" in err and len(err.strip().splitlines()) == 1


def test_a_case_file_that_is_not_an_object_is_named_in_one_line(tmp_path, capsys):
    (tmp_path / "a_eval_flat.json").write_text("[1, 2]\n")
    with pytest.raises(SystemExit) as exit_:
        table.main(["--case", "flat", f"A={tmp_path / 'a'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "a_eval_flat.json: not a suite case's figures" in err and len(err.strip().splitlines()) == 1


def test_the_joystick_case_counts_the_commands_followed_and_names_those_that_are_not(tmp_path, capsys):
    followed = {"command": [0.0, 0.0, 1.0], "achieved": [0.0, 0.0, 0.9], "within": {"wz": True}, "survival_rate": 1.0}
    slow = {"command": [0.5, 0.0, 0.0], "achieved": [0.411, -0.02, 0.0], "within": {"vx": False}, "survival_rate": 1.0}
    fell = {"command": [-1.0, 0.0, 0.0], "achieved": [-1.0, 0.0, 0.0], "within": {"vx": True}, "survival_rate": 0.75}
    figures = {
        "tolerance": 0.15,
        "commands_followed": 1,
        "commands": 3,
        "lowest_ratio": 0.822,
        "highest_ratio": 1.0,
        "per_command": [followed, slow, fell],
    }
    write(tmp_path, "a", "command_range", figures)
    assert table.main([f"A={tmp_path / 'a'}"]) == 0
    assert "| command_range | 1 of 3 within 15 % (ratios 0.82-1.00) |" in capsys.readouterr().out
    assert table.main(["--case", "command_range", f"A={tmp_path / 'a'}"]) == 0
    rows = {line.split(" | ")[0][2:]: line.split(" | ")[1][:-2] for line in capsys.readouterr().out.splitlines()[2:]}
    assert rows["commands followed"] == "1 of 3"
    assert (
        rows["not followed: command -> achieved (vx, vy, wz)"]
        == "(0.5, 0, 0) -> (0.41, -0.02, 0.00); (-1, 0, 0) -> (-1.00, 0.00, 0.00)"
    )
