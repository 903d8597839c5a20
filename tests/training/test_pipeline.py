"""python -m training.pipeline: a line's stages chain from scratch in one folder, a stopped line continues where it
stopped, and bad input is a one-line error before any work."""

import subprocess
import sys

import pytest
import yaml

from training.pipeline import LINE_FILE, main
from training.stages.run_folder import open_run

pytestmark = pytest.mark.slow


def _pipeline(*arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "training.pipeline", *arguments], capture_output=True, text=True, timeout=600
    )


def test_the_paloco_line_chains_teacher_student_residual_and_continues_a_stopped_stage(tmp_path):
    out = tmp_path / "line"
    assert main(["--variant", "paloco", "--seed", "7", "--preset", "smoke", "--out", str(out), "--no-progress"]) == 0
    assert yaml.safe_load((out / LINE_FILE).read_text()) == {"variant": "paloco", "seed": 7, "preset": "smoke"}
    for stage in ("teacher", "student", "residual"):
        assert (out / stage / "policy.pt").is_file()
    student, residual = open_run(out / "student"), open_run(out / "residual")
    assert student.config.teacher == str(out / "teacher")
    assert residual.config.student == str(out / "student")
    assert open_run(out / "teacher").config.env.seed == 7

    # The residual stopped after its first checkpoint: the same command continues it, and only it.
    (out / "residual" / "policy.pt").unlink()
    (out / "residual" / "checkpoint_000002.pt").unlink()
    teacher_files = sorted(path.name for path in (out / "teacher").iterdir())
    result = _pipeline("--variant", "paloco", "--seed", "7", "--preset", "smoke", "--out", str(out), "--no-progress")
    assert result.returncode == 0, result.stderr
    assert "teacher finished" in result.stdout and "student finished" in result.stdout
    assert "continuing" in result.stdout and "checkpoint_000001.pt (iteration 1)" in result.stdout
    assert (out / "residual" / "checkpoint_000002.pt").is_file() and (out / "residual" / "policy.pt").is_file()
    assert sorted(path.name for path in (out / "teacher").iterdir()) == teacher_files


def test_a_baseline_line_has_no_residual_and_a_stage_stopped_before_its_first_checkpoint_starts_again(tmp_path):
    out = tmp_path / "robust"
    assert main(["--variant", "robust", "--seed", "1", "--preset", "smoke", "--out", str(out), "--no-progress"]) == 0
    assert sorted(path.name for path in out.iterdir()) == [LINE_FILE, "student", "teacher"]
    for path in (out / "student").iterdir():
        if path.name != "config.yaml":
            path.unlink() if path.is_file() else None
    assert main(["--variant", "robust", "--seed", "1", "--preset", "smoke", "--out", str(out), "--no-progress"]) == 0
    assert (out / "student" / "policy.pt").is_file()


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--variant", "mefa", "--seed", "0"], "invalid choice: 'mefa'"),
        (["--variant", "paloco", "--seed", "-1"], "--seed must be in [0, 2^32)"),
        (["--variant", "paloco", "--seed", str(2**32)], "--seed must be in [0, 2^32)"),
        (["--variant", "paloco", "--seed", "0", "--preset", "no_such_preset"], "no preset named 'no_such_preset'"),
    ],
)
def test_bad_arguments_are_one_line_errors_before_any_folder_is_made(tmp_path, arguments, message):
    out = tmp_path / "line"
    result = _pipeline(*arguments, "--out", str(out))
    assert result.returncode == 2
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_an_out_folder_of_another_line_or_seed_or_not_a_line_is_refused(tmp_path):
    out = tmp_path / "line"
    out.mkdir()
    (out / LINE_FILE).write_text(yaml.safe_dump({"variant": "paloco", "seed": 0, "preset": "smoke"}))
    for variant, seed in (("sefa", "0"), ("paloco", "1")):
        result = _pipeline("--variant", variant, "--seed", seed, "--preset", "smoke", "--out", str(out))
        assert result.returncode == 2 and "holds the paloco line of seed 0" in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
    assert sorted(path.name for path in out.iterdir()) == [LINE_FILE]
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("someone's files")
    result = _pipeline("--variant", "paloco", "--seed", "0", "--preset", "smoke", "--out", str(other))
    assert result.returncode == 2 and "not a pipeline folder" in result.stderr
