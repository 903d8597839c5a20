"""training.evaluation.suite: one JSON file per case, resumable, errors as one line."""

import json

import pytest

from paloco_drake.policies import load_policy
from training.evaluation import suite

TINY = (
    suite.Case("flat", "mujoco", ("--preset", "smoke", "--num-envs", "2", "--duration", "0.5", "--settle", "0.1")),
    suite.Case("drake_walk", "drake", ("--protocol", "walk", "--trials", "1")),
)


@pytest.fixture
def tiny_cases(monkeypatch):
    monkeypatch.setattr(suite, "CASES", TINY)
    monkeypatch.setattr(suite, "CASE_NAMES", tuple(case.name for case in TINY))


def test_each_case_writes_its_json_and_an_existing_file_is_kept(tiny_cases, tmp_path, capsys):
    assert suite.main(["--policy", "paloco_teacher", "--out", str(tmp_path), "--cases", "flat", "drake_walk"]) == 0
    figures = json.loads((tmp_path / "paloco_teacher_eval_flat.json").read_text())
    assert figures["policy"] == "paloco_teacher" and 0.0 <= figures["survival_rate"] <= 1.0
    assert figures["action_clip"] == load_policy("paloco_teacher").action_clip  # the clip it ran at, the file's
    assert not (tmp_path / "paloco_teacher_eval_drake_walk.json").exists()  # teachers: MuJoCo only
    (tmp_path / "paloco_teacher_eval_flat.json").write_text("kept\n")
    assert suite.main(["--policy", "paloco_teacher", "--out", str(tmp_path), "--cases", "flat"]) == 0
    assert (tmp_path / "paloco_teacher_eval_flat.json").read_text() == "kept\n"
    assert "exists, skipped" in capsys.readouterr().err


def test_a_failing_case_is_one_line_and_writes_nothing(tiny_cases, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(suite, "CASES", (suite.Case("flat", "mujoco", ("--num-envs", "0")),))
    assert suite.main(["--policy", "paloco", "--out", str(tmp_path), "--cases", "flat"]) == 2
    assert "--num-envs" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
