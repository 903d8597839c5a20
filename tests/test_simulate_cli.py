"""`python -m paloco_drake.simulate`: outputs, and clear errors for bad input."""

import csv
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

import paloco_drake.evaluation as evaluation_module
from paloco_drake.models.go1 import constants
from paloco_drake.policies import load_policy_file, save_policy
from paloco_drake.policy.student import StudentPolicy
from paloco_drake.simulate import main


def test_simulate_writes_the_log_and_the_figure(tmp_path, capsys):
    assert main(["--scenario", "kick", "--duration", "2.5", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "real-time factor" in printed
    with (tmp_path / "log.csv").open() as file:
        rows = list(csv.reader(file))
    header = rows[0]
    for column in (
        "time",
        "p_WB_z",
        "v_WB_B_y",
        "q_FR_hip",
        "v_RL_calf",
        "tau_FL_thigh",
        "force_W_y",
        "command_vx",
        "contact_RR",
        "quaternion_WB_w",
    ):
        assert column in header
    assert len(rows) - 1 == pytest.approx(2.5 / 0.005, abs=2)
    assert (tmp_path / "summary.png").stat().st_size > 10_000


def test_simulate_runs_a_policy_file(tmp_path):
    torch.manual_seed(0)
    module = StudentPolicy(latent_dim=4, history_hidden=(16,), actor_hidden=(16,))
    with torch.no_grad():
        for parameter in module.parameters():
            parameter.mul_(0.01)  # a nearly-still policy
    path = tmp_path / "tiny.pt"
    save_policy(module, "student", module.policy_kwargs(), path)
    loaded = load_policy_file(path)
    history = torch.randn(1, 50, 45)
    torch.testing.assert_close(loaded(history), module(history))
    assert (
        main(
            [
                "--scenario",
                "walk",
                "--command",
                "0.5",
                "0",
                "0",
                "--duration",
                "1.2",
                "--policy",
                str(path),
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 0
    )


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--scenario", "moonwalk"], "unknown scenario 'moonwalk'"),
        (["--policy", "/nowhere/policy.pt"], "not found"),
        (["--duration", "0"], "--duration must be positive"),
        (["--duration", "inf"], "--duration must be positive and finite, got inf"),
        (["--duration", "1e7"], "longer than the 3600 s a run may take"),
        (["--command", "nan", "0", "0"], "command vx = nan is outside the trained range"),
        (["--command", "1e9", "0", "0"], "command vx = 1000000000.0 is outside the trained range [-1.0, 1.0] m/s"),
        (["--command", "0", "0", "-1.5"], "command wz = -1.5 is outside"),
        (["--scenario", "stand", "--command", "1", "0", "0"], "the stand scenario takes no --command"),
        (["--scenario", "walk", "--pendulum-mass", "2.2"], "the walk scenario takes no --pendulum-mass"),
        (["--scenario", "pendulum", "--pendulum-mass", "0"], "bob_mass must be positive"),
        (["--scenario", "pendulum", "--pendulum-mass", "500"], "beyond the 20.0 kg limit"),
    ],
)
def test_bad_input_gets_a_one_line_error(arguments, message, tmp_path, capsys):
    assert main([*arguments, "--out", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert "simulated" not in captured.out  # refused before any work
    error = captured.err.strip()
    assert message in error
    assert len(error.splitlines()) == 1


@pytest.mark.parametrize("arguments", [["--duration", "soon"], ["--command", "1", "0"], ["--frobnicate"]])
def test_malformed_arguments_get_a_one_line_error(arguments, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(arguments)
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("error: ")
    assert len(error.splitlines()) == 1


def test_an_output_folder_that_cannot_be_written_is_refused_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["--out", str(blocker / "out"), "--duration", "0.1"]) == 2
    assert "cannot create the output folder" in capsys.readouterr().err
    if not os.access("/sys", os.W_OK):
        assert main(["--out", "/sys", "--duration", "0.1"]) == 2  # a read-only folder that exists
        error = capsys.readouterr()
        assert "cannot write to the output folder '/sys'" in error.err
        assert "simulated" not in error.out  # refused before any simulation


def _tiny_student_file(path, kwargs_extra=None, nan=False):
    module = StudentPolicy(latent_dim=4, history_hidden=(8,), actor_hidden=(8,))
    save_policy(module, "student", {**module.policy_kwargs(), **(kwargs_extra or {})}, path)
    if nan:  # written around save_policy, which refuses non-finite weights itself
        payload = torch.load(path, weights_only=True)
        payload["state_dict"]["history_encoder.0.weight"][0, 0] = float("nan")
        torch.save(payload, path)
    return path


def test_a_policy_file_with_wrong_kwargs_is_a_one_line_error(tmp_path, capsys):
    path = _tiny_student_file(tmp_path / "wrong_kwargs.pt", {"dropout": 0.5})
    assert main(["--policy", str(path), "--out", str(tmp_path), "--duration", "0.1"]) == 2
    error = capsys.readouterr().err.strip()
    assert "its kwargs do not build architecture 'student'" in error and "dropout" in error
    assert len(error.splitlines()) == 1


def test_a_policy_file_with_nan_weights_is_refused_before_the_run(tmp_path, capsys):
    path = _tiny_student_file(tmp_path / "nan.pt", nan=True)
    assert main(["--policy", str(path), "--out", str(tmp_path), "--duration", "0.1"]) == 2
    captured = capsys.readouterr()
    assert "weights history_encoder.0.weight hold NaN or infinite values" in captured.err
    assert "simulated" not in captured.out


def test_the_pendulum_scenario_reports_the_delivered_impulse(tmp_path, capsys, monkeypatch):
    # The run's log, kept from the real run_scenario that simulate calls, to hold the printed figures against.
    runs, run_scenario = [], evaluation_module.run_scenario

    def run_scenario_keeping_the_log(evaluation, scenario, *args, **kwargs):
        runs.append((scenario, run_scenario(evaluation, scenario, *args, **kwargs)))
        return runs[-1][1]

    monkeypatch.setattr(evaluation_module, "run_scenario", run_scenario_keeping_the_log)
    assert main(["--scenario", "pendulum", "--pendulum-mass", "4.6", "--duration", "4.1", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    number = r"([+-]?\d+\.\d+)"
    vector = rf"\({number}, {number}, {number}\)"
    line = re.search(
        rf"pendulum \(4\.6 kg\): contact from t = {number} s; delivered impulse \(N s, world x y z\) "
        rf"first strike {vector}, in all {vector}",
        printed,
    )
    assert line is not None, printed
    ((scenario, log),) = runs
    pendulum, config = log.pendulum, log.pendulum.config
    contact_time = float(line[1])
    first_strike_W = np.array([float(line[k]) for k in (2, 3, 4)])
    # When: the bob's surface meets the trunk's face reach_before_bottom before the bottom of the swing, which it
    # reaches at the hit time. The plant steps every 5 ms and the bob starts swinging at the first step after the
    # release, so the first step that sees contact falls within a step and a half of that (as the aim test).
    expected_contact = scenario.pendulum.hit_time - config.reach_before_bottom / config.bottom_speed
    assert abs(contact_time - expected_contact) <= 1.5 * pendulum.time_step
    # What: the printed first-strike impulse is what the bob lost, its mass times its velocity change across the
    # strike, along its swing (the contact is the only horizontal force on it there: gravity is vertical and the
    # rod within a degree of the vertical; rod tension makes the vertical components differ).
    swing_W = np.array([-np.sin(pendulum.swing_yaw), np.cos(pendulum.swing_yaw), 0.0])
    strike = pendulum.first_strike
    v_bob_change_W = pendulum.bob_motion[strike.start - 1, 3:6] - pendulum.bob_motion[strike.stop, 3:6]
    assert first_strike_W @ swing_W == pytest.approx(config.bob_mass * v_bob_change_W @ swing_W, rel=0.02)


@pytest.mark.parametrize("teacher", ["paloco_teacher", "sefa_teacher", "robust_teacher"])
def test_the_teachers_run_in_drake(teacher, tmp_path, capsys):
    assert main(["--policy", teacher, "--scenario", "walk", "--duration", "2.0", "--out", str(tmp_path)]) == 0
    assert "stayed up" in capsys.readouterr().out


def test_a_teacher_runs_on_a_go1_model_file(tmp_path, capsys):
    # A plant config of the entry point's own (the model file) asks for the sampled contact results S_t reads.
    model = str(constants.go1_mjcf_path())
    arguments = ["--policy", "paloco_teacher", "--go1-model", model, "--duration", "0.5", "--out", str(tmp_path)]
    assert main(arguments) == 0
    assert "stayed up" in capsys.readouterr().out


def test_a_scenario_file_runs_and_a_bad_one_is_named(tmp_path, capsys):
    good = tmp_path / "good.yaml"
    good.write_text("name: short_walk\ndescription: walk\nduration: 0.3\ncommand_schedule: [[0.0, 0.5, 0.0, 0.0]]\n")
    assert main(["--scenario-file", str(good), "--out", str(tmp_path / "out")]) == 0
    assert "scenario short_walk" in capsys.readouterr().out
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ndescription: y\nduration: 0.3\nterrain: {slope: 0.1}\n")
    assert main(["--scenario-file", str(bad), "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err.strip()
    assert "unknown key terrain.slope" in error and len(error.splitlines()) == 1


def test_a_file_that_is_not_a_policy_is_refused(tmp_path, capsys):
    bogus = tmp_path / "bogus.pt"
    torch.save({"hello": torch.zeros(2)}, bogus)
    assert main(["--policy", str(bogus), "--out", str(tmp_path)]) == 2
    assert "not a paloco_drake policy file" in capsys.readouterr().err
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"\x00not a zip")
    assert main(["--policy", str(garbage), "--out", str(tmp_path)]) == 2
    assert "not a loadable policy file" in capsys.readouterr().err


def test_the_module_entry_point_exits_non_zero_without_a_traceback(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "paloco_drake.simulate", "--scenario", "nope", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert "unknown scenario" in result.stderr


def test_the_html_replay_follows_the_robot(tmp_path, capsys):
    import base64
    import re

    assert main(["--scenario", "walk", "--duration", "1.5", "--html", "--out", str(tmp_path)]) == 0
    html = (tmp_path / "replay.html").read_text()
    commands = [base64.b64decode(chunk) for chunk in re.findall(r"base64,([A-Za-z0-9+/=]+)\"", html)]
    animations = [command for command in commands if b"animation" in command]
    assert len(animations) == 1
    # The scene is shifted along the trunk's path (the grid too), the camera left where it looks at the origin;
    # tests/test_replay_view.py checks in a browser that this keeps the robot in view.
    assert b"/Grid" in animations[0] and b"/Cameras/default" not in animations[0]
