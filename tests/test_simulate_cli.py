"""`python -m paloco_drake.simulate`: outputs, and clear errors for bad input."""

import csv
import subprocess
import sys

import pytest
import torch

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
    ],
)
def test_bad_input_gets_a_one_line_error(arguments, message, tmp_path, capsys):
    assert main([*arguments, "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err.strip()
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
