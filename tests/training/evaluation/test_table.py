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
