"""Bad input to the MuJoCo entry points: a one-line error (exit 2) before any work, never a figure made of NaN,
and nothing half-written left behind."""

import pytest
import torch
import yaml

from paloco_drake.policies import PolicyLoadError, load_policy, load_policy_file, save_policy
from paloco_drake.policy.student import StudentPolicy
from training import evaluate, export, train
from training.env.config import load_env_config
from training.evaluation.protocols import NonFiniteError, evaluation_env_config
from training.evaluation.protocols import evaluate as evaluate_walk
from training.typed_config import PRESET_DIRECTORY


def _tiny_student() -> StudentPolicy:
    torch.manual_seed(0)
    return StudentPolicy(latent_dim=4, history_hidden=(8,), actor_hidden=(8,))


@pytest.fixture
def nan_policy_file(tmp_path):
    """A policy file whose weights hold a NaN (written around save_policy's own refusal)."""
    policy = _tiny_student()
    path = tmp_path / "nan.pt"
    save_policy(policy, "student", policy.policy_kwargs(), path)
    payload = torch.load(path, weights_only=True)
    first = next(iter(payload["state_dict"]))
    payload["state_dict"][first][0] = float("nan")
    torch.save(payload, path)
    return path


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--lateral-impulse", "nan", "--trials", "2"], "expected a finite number"),
        (["--constant-force", "nan", "0", "0", "--force-window", "8", "11"], "expected a finite number"),
        (["--command", "nan", "0", "0"], "expected a finite number"),
        (["--command", "1e9", "0", "0"], "--command VX must be in [-1, 1] (the trained command range)"),
        (["--duration", "inf"], "expected a finite number"),
        (["--duration", "1e6"], "--duration must be in (0, 3600]"),
        (["--num-envs", "0"], "--num-envs must be in [1, 65536]"),
        (["--seed", "-1"], "--seed must be in [0, 2^32)"),
        (["--lateral-impulse", "-3"], "--lateral-impulse must be in [0, 100]"),
        (["--constant-force", "0", "1e5", "0", "--force-window", "8", "11"], "--constant-force must be in"),
        (["--constant-force", "0", "30", "0"], "go together"),
        (["--stairs", "0"], "--stairs must be in (0, 0.25]"),
        (["--stairs", "0.05", "--lateral-impulse", "16.6"], "--stairs is a walk"),
        (["--stair-risers", "box"], "--stair-risers goes with --stairs"),
        (["--stairs", "0.05", "--stair-risers", "cliff"], "invalid choice"),
    ],
)
def test_evaluate_refuses_bad_numbers_before_any_work(arguments, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main(["--policy", "paloco", *arguments])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1


def test_a_policy_with_nan_weights_is_refused_by_evaluate_export_and_the_loader(nan_policy_file, tmp_path, capsys):
    with pytest.raises(PolicyLoadError, match="NaN or infinite"):
        load_policy_file(nan_policy_file)
    assert evaluate.main(["--policy", str(nan_policy_file), "--num-envs", "2", "--json"]) == 2
    assert "NaN or infinite" in capsys.readouterr().err
    assert export.main(["--policy", str(nan_policy_file), "--out", str(tmp_path / "exported")]) == 2
    assert "NaN or infinite" in capsys.readouterr().err
    assert not (tmp_path / "exported").exists() or not any((tmp_path / "exported").iterdir())
    policy = _tiny_student()
    with torch.no_grad():
        next(policy.parameters())[0] = float("inf")
    with pytest.raises(PolicyLoadError, match="NaN or infinite"):
        save_policy(policy, "student", policy.policy_kwargs(), tmp_path / "inf.pt")
    assert not list(tmp_path.glob("inf.pt*"))


def test_a_policy_file_with_wrong_kwargs_is_a_named_error(tmp_path):
    policy = _tiny_student()
    path = tmp_path / "wrong.pt"
    save_policy(policy, "student", {**policy.policy_kwargs(), "depth": 3}, path)
    with pytest.raises(PolicyLoadError, match="its kwargs do not build architecture 'student'"):
        load_policy_file(path)


class _NanAfter(torch.nn.Module):
    """Walks with a working policy, then outputs NaN in world 1 from its fourth call."""

    def __init__(self, policy):
        super().__init__()
        self.policy, self.calls = policy, 0

    def forward(self, history):
        self.calls += 1
        action = self.policy(history)
        if self.calls >= 4:
            action[1] = float("nan")
        return action


def test_a_non_finite_action_stops_an_evaluation_with_where_and_when():
    config = evaluation_env_config(load_env_config("smoke"), num_envs=3, duration=1.0, command=(1.0, 0.0, 0.0), seed=0)
    with pytest.raises(NonFiniteError, match=r"not finite at t = 0\.06 s in worlds \[1\]"):
        evaluate_walk(_NanAfter(load_policy("mefa")), config, settle=0.0)


def test_export_checks_its_output_before_the_work_and_leaves_no_temporary_file(tmp_path, capsys):
    (tmp_path / "a_file").write_text("")
    with pytest.raises(SystemExit) as exit_info:
        export.main(["--policy", "mefa", "--out", str(tmp_path / "a_file")])
    assert exit_info.value.code == 2 and "is a file, not a folder" in capsys.readouterr().err
    run = tmp_path / "run"
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        export.main(["--run", str(run), "--out", str(tmp_path)])
    assert exit_info.value.code == 2 and "is a folder; give the file's path" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".*.tmp"))
    teacher_checkpoint = run / "checkpoint_000002.pt"
    assert (
        export.main(["--run", str(run), "--checkpoint", str(teacher_checkpoint), "--out", str(tmp_path / "t.pt")]) == 0
    )
    student_run = tmp_path / "student"
    assert train.main(["student", "--teacher", str(run), "--preset", "smoke", "--run-dir", str(student_run)]) == 0
    capsys.readouterr()
    foreign = student_run / "checkpoint_000001.pt"
    assert export.main(["--run", str(run), "--checkpoint", str(foreign), "--out", str(tmp_path / "x.pt")]) == 2
    assert "is from a student run, not from the teacher run" in capsys.readouterr().err


@pytest.mark.parametrize(
    "section, key, value, message",
    [
        ("env", "num_envs", "-4", "num_envs: must be positive, got -4"),
        ("env", "num_envs", "0", "num_envs: must be positive, got 0"),
        ("env", "episode_length", "-2.0", "episode_length: must be at least one policy step"),
        ("env", "seed", "-1", "seed: must be in [0, 4294967296)"),
        ("env", "episode_length", ".nan", "episode_length: expected a finite number"),
        ("teacher", "iterations", "0", "teacher.iterations: must be positive, got 0"),
    ],
)
def test_a_preset_with_an_impossible_value_is_refused_before_a_run_folder_is_written(
    section, key, value, message, tmp_path, capsys
):
    document = yaml.safe_load((PRESET_DIRECTORY / "smoke.yaml").read_text())
    document[section][key] = yaml.safe_load(value)
    preset = tmp_path / "bad.yaml"
    preset.write_text(yaml.safe_dump(document))
    run = tmp_path / "run"
    assert train.main(["teacher", "--preset", str(preset), "--run-dir", str(run), "--no-progress"]) == 2
    assert message in capsys.readouterr().err
    assert not run.exists()


def test_ppo_steps_per_env_zero_and_a_negative_seed_argument_are_refused(tmp_path, capsys):
    preset = tmp_path / "bad.yaml"
    preset.write_text("teacher:\n  ppo:\n    num_steps_per_env: 0\n")
    assert train.main(["teacher", "--preset", str(preset), "--run-dir", str(tmp_path / "a")]) == 2
    assert "teacher.ppo.num_steps_per_env: must be positive, got 0" in capsys.readouterr().err
    assert train.main(["teacher", "--preset", "smoke", "--seed", "-1", "--run-dir", str(tmp_path / "b")]) == 2
    assert "--seed must be in [0, 2^32)" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
