"""python -m analysis.hit_record: the figure and the table of a hit record, on a record whose answers are known."""

import csv

import numpy as np
import pytest

from analysis import hit_record
from training.evaluation.hit_record import save_hit_record

DT = 0.02
BEFORE, AFTER = 25, 100
TRIALS = 3
TEACHER_PEAK, STUDENT_GAIN = 4.0, -0.5
FALL_ROW = BEFORE + 5
"""Trial 2 falls 0.1 s after its hit; its rows from there are the reset world's (garbage here)."""


def _record() -> tuple[dict, dict]:
    time = (np.arange(BEFORE + AFTER) - BEFORE) * DT
    bump = np.where(time >= 0.0, np.exp(-np.maximum(time, 0.0) / 0.1), 0.0)
    offsets = np.array([0.3, -1.0, 2.0])[:, None, None]  # each trial's own pre-hit value
    teacher_force = offsets + TEACHER_PEAK * bump[None, :, None] * np.array([1.0, -0.5, 0.25])
    student_force = offsets + STUDENT_GAIN * (teacher_force - offsets)
    terrain = np.zeros((TRIALS, time.size, 16))
    terrain[:, :, 3] = 0.7 * bump  # one entry of a wide group moves
    fallen = np.zeros((TRIALS, time.size), dtype=bool)
    fallen[2, FALL_ROW:] = True
    teacher_force[2, FALL_ROW:] = student_force[2, FALL_ROW:] = 100.0
    force_B = np.zeros((TRIALS, time.size, 3))
    force_B[:, (time >= 0) & (time < 0.1 - DT / 2), 1] = 166.0
    arrays = {
        "time_from_hit_s": time,
        "hit_time_s": np.array([3.2, 3.5, 3.9]),
        "force_observation_B": force_B,
        "applied_force_W": force_B,
        "v_WB_B": np.zeros((TRIALS, time.size, 3)),
        "yaw_rate": np.zeros((TRIALS, time.size)),
        "fallen": fallen,
        "teacher_latent_force": teacher_force,
        "student_latent_force": student_force,
        "teacher_latent_terrain": terrain,
        "student_latent_terrain": terrain * 0.0,
        "residual_correction": np.full((TRIALS, time.size), 0.4),
    }
    metadata = {
        "policy": "paloco",
        "teacher": "paloco_teacher",
        "protocol": "lateral_impulse",
        "impulse_ns": 16.6,
        "force_N": 166.0,
        "pulse_duration_s": 0.1,
        "seed": 1,
        "dt": DT,
        "blind": None,
        "latent_groups": ["force", "terrain"],
        "latent_sources": ["student", "teacher"],
    }
    return arrays, metadata


def test_the_table_gives_peak_changes_from_the_pre_hit_value_and_the_correlation_with_the_teacher(tmp_path, capsys):
    arrays, metadata = _record()
    path = tmp_path / "hit.npz"
    save_hit_record(path, arrays, metadata)
    assert hit_record.main([str(path), "--out", str(tmp_path / "out")]) == 0
    printed = capsys.readouterr().out
    assert (tmp_path / "out" / "hit.png").stat().st_size > 10_000
    with open(tmp_path / "out" / "hit_summary.csv") as file:
        rows = {(row["group"], row["source"]): row for row in csv.DictReader(file)}
    force_teacher, force_student = rows[("force", "teacher")], rows[("force", "student")]
    # The change is from each trial's own pre-hit value; the fallen trial's garbage rows are left out.
    assert float(force_teacher["peak_change"]) == pytest.approx(TEACHER_PEAK)
    assert float(force_student["peak_change"]) == pytest.approx(abs(STUDENT_GAIN) * TEACHER_PEAK)
    assert float(force_student["correlation_with_teacher"]) == pytest.approx(-1.0)
    assert float(force_teacher["spread_before"]) == pytest.approx(0.0, abs=1e-12)
    assert float(rows[("terrain", "teacher")]["peak_change"]) == pytest.approx(0.7)
    # A student that holds its estimate constant has no correlation to give.
    assert rows[("terrain", "student")]["correlation_with_teacher"] == "nan"
    assert "1 fell" in printed and "force     student        2.000" in printed and "-1.000" in printed


def test_bad_input_is_a_one_line_error(tmp_path, capsys):
    not_a_record = tmp_path / "other.npz"
    np.savez(not_a_record, values=np.zeros(3))
    for arguments, message in (
        ([str(tmp_path / "missing.npz")], "no hit record at"),
        ([str(not_a_record)], "is not a hit record: it lacks policy"),
    ):
        assert hit_record.main([*arguments, "--out", str(tmp_path / "out")]) == 2
        error = capsys.readouterr().err
        assert message in error and error.count("\n") == 1
    assert not (tmp_path / "out").exists()
