"""The run-folder module: typed config.yaml round trips per stage, one-line errors for missing or foreign folders,
the newest readable checkpoint, and a resume that trains to the run's saved iteration target."""

import pytest
import yaml

from paloco_drake.typed_yaml import ConfigError
from training import train
from training.stages.checkpoints import CheckpointError, load_checkpoint, save_checkpoint
from training.stages.config import load_stage_config
from training.stages.run_folder import (
    ResidualRunConfig,
    RunFolder,
    StudentRunConfig,
    TeacherRunConfig,
    checkpoint_files,
    newest_checkpoint,
    open_run,
)


def _configs() -> dict:
    teacher_env, teacher = load_stage_config("teacher", "smoke")
    student_env, student = load_stage_config("student", "smoke")
    residual_env, residual = load_stage_config("residual", "smoke")
    return {
        "teacher": TeacherRunConfig(variant="sefa", env=teacher_env, teacher=teacher, target_iterations=7),
        "student": StudentRunConfig(
            variant="paloco",
            teacher="/runs/teacher",
            teacher_actor_kwargs={"variant": "paloco", "hidden_dims": [32, 16], "activation": "elu"},
            student_policy_kwargs={"latent_dim": 22, "history_hidden": [32, 16]},
            env=student_env,
            student=student,
        ),
        "residual": ResidualRunConfig(
            student="mefa",
            student_policy_kwargs={"latent_dim": 22},
            critic_hidden=(32, 16),
            critic_exclude_force=True,
            env=residual_env,
            residual=residual,
            critic_from=None,
        ),
    }


@pytest.mark.parametrize("stage", ["teacher", "student", "residual"])
def test_each_stages_config_round_trips_through_config_yaml(stage, tmp_path):
    config = _configs()[stage]
    RunFolder.create(tmp_path / stage, config)
    assert yaml.safe_load((tmp_path / stage / "config.yaml").read_text())["stage"] == stage
    opened = open_run(tmp_path / stage, stage)
    assert opened.stage == stage and opened.config == config


def test_missing_empty_foreign_and_broken_run_folders_are_one_line_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such folder"):
        open_run(tmp_path / "nothing", "teacher", "--resume")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no config.yaml there; give the folder of a teacher run"):
        open_run(tmp_path / "empty", "teacher")
    RunFolder.create(tmp_path / "student_run", _configs()["student"])
    with pytest.raises(ConfigError, match="is a 'student' run, not a teacher run"):
        open_run(tmp_path / "student_run", "teacher")
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "config.yaml").write_text("stage: teacher\nvariant: paloco\nteacher: {}\nenv: {nun_envs: 4}\n")
    with pytest.raises(ConfigError, match=r"unknown key env\.nun_envs"):
        open_run(broken)
    (broken / "config.yaml").write_text("stage: teacher\nvariant: mefa\nteacher: {}\nenv: {}\n")
    with pytest.raises(ConfigError, match="unknown teacher variant 'mefa'"):
        open_run(broken)
    (broken / "config.yaml").write_text("stage: critic\n")
    with pytest.raises(ConfigError, match="names stage 'critic'"):
        open_run(broken)


def test_a_new_run_refuses_a_folder_that_holds_one(tmp_path):
    RunFolder.create(tmp_path / "run", _configs()["teacher"])
    with pytest.raises(ConfigError, match="already holds a run; use --resume"):
        RunFolder.create(tmp_path / "run", _configs()["teacher"])
    (tmp_path / "a_file").write_text("")
    with pytest.raises(ConfigError, match="is a file"):
        RunFolder.create(tmp_path / "a_file", _configs()["teacher"])


def test_the_newest_readable_checkpoint_is_used_and_the_skipped_one_named(tmp_path):
    run = RunFolder.create(tmp_path / "run", _configs()["teacher"])
    with pytest.raises(CheckpointError, match="holds no checkpoint yet"):
        run.checkpoint()
    for iteration in (50, 100):
        save_checkpoint({"completed_iterations": iteration}, run.path / f"checkpoint_{iteration:06d}.pt")
    assert [path.name for path in checkpoint_files(run.path)] == ["checkpoint_000100.pt", "checkpoint_000050.pt"]
    path, payload = run.checkpoint()
    assert path.name == "checkpoint_000100.pt" and payload["completed_iterations"] == 100 and not run.notes
    newest = run.path / "checkpoint_000100.pt"
    newest.write_bytes(newest.read_bytes()[:100])  # truncated, e.g. by a full disk
    path, payload = run.checkpoint()
    assert path.name == "checkpoint_000050.pt" and payload["completed_iterations"] == 50
    assert run.notes == [f"note: checkpoint_000100.pt in {run.path} unreadable; using checkpoint_000050.pt"]
    (run.path / "checkpoint_000050.pt").write_bytes(b"")
    with pytest.raises(CheckpointError, match=r"no readable checkpoint .*checkpoint_000100.pt, checkpoint_000050.pt"):
        run.checkpoint()


def test_a_checkpoint_of_another_stages_run_is_refused(tmp_path):
    teacher = RunFolder.create(tmp_path / "teacher", _configs()["teacher"])
    student = RunFolder.create(tmp_path / "student", _configs()["student"])
    save_checkpoint({"completed_iterations": 1}, student.path / "checkpoint_000001.pt")
    with pytest.raises(ConfigError, match="is from a student run, not from the teacher run"):
        teacher.checkpoint(student.path / "checkpoint_000001.pt")


def test_a_resume_trains_to_the_saved_target_and_iterations_extend_it(tmp_path, capsys):
    run = tmp_path / "run"
    arguments = ["teacher", "--preset", "smoke", "--run-dir", str(run), "--iterations", "3", "--no-progress"]
    assert train.main(arguments) == 0
    assert open_run(run).config.target_iterations == 3
    # As if stopped after iteration 2 of 3 (the preset's own count is 2).
    newest_checkpoint(run).unlink()
    capsys.readouterr()
    assert train.main(["teacher", "--resume", str(run), "--no-progress"]) == 0
    assert "1 iterations to iteration 3" in capsys.readouterr().out
    assert load_checkpoint(newest_checkpoint(run))["completed_iterations"] == 3
    # At the target a resume says so; --iterations N trains N more and moves the target.
    assert train.main(["teacher", "--resume", str(run), "--no-progress"]) == 0
    assert "is at its target of 3 iterations" in capsys.readouterr().out
    assert train.main(["teacher", "--resume", str(run), "--iterations", "1", "--no-progress"]) == 0
    assert load_checkpoint(newest_checkpoint(run))["completed_iterations"] == 4
    assert open_run(run).config.target_iterations == 4


def test_a_resume_and_an_export_fall_back_past_a_truncated_newest_checkpoint(tmp_path, capsys):
    run = tmp_path / "run"
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(run), "--no-progress"]) == 0
    newest = newest_checkpoint(run)
    newest.write_bytes(newest.read_bytes()[:1000])
    capsys.readouterr()
    from training import export

    assert export.main(["--run", str(run), "--out", str(tmp_path / "policy.pt")]) == 0
    assert "checkpoint_000002.pt" in capsys.readouterr().out and (tmp_path / "policy.pt").is_file()
    assert train.main(["teacher", "--resume", str(run), "--iterations", "1", "--no-progress"]) == 0
    output = capsys.readouterr().out
    assert "unreadable; using checkpoint_000001.pt" in output and "(iteration 1)" in output
    assert load_checkpoint(newest_checkpoint(run))["completed_iterations"] == 2
