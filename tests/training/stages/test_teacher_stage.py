"""The teacher stage end to end with the smoke preset: train, checkpoint, resume, export, evaluate."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from paloco_drake.metrics import duty_factors, foot_slip_speed, masked_mean, mean_abs_per_world_mean
from paloco_drake.policies import load_policy_file
from training import evaluate, export, train
from training.stages.checkpoints import CheckpointError, load_checkpoint, save_checkpoint
from training.stages.run_folder import newest_checkpoint

REPOSITORY_ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("variant", ["paloco", "sefa", "robust"])
def test_smoke_run_of_each_variant_writes_checkpoints_and_a_policy(variant, tmp_path):
    run = tmp_path / variant
    assert (
        train.main(["teacher", "--variant", variant, "--preset", "smoke", "--run-dir", str(run), "--no-progress"]) == 0
    )
    assert (run / "config.yaml").is_file()
    assert yaml.safe_load((run / "config.yaml").read_text())["variant"] == variant
    assert newest_checkpoint(run).name == "checkpoint_000002.pt"
    assert list(run.glob("events.out.tfevents.*"))
    policy = load_policy_file(run / "policy.pt")
    assert policy.variant == variant


def test_resume_continues_iterations_optimizer_and_curricula(tmp_path):
    run = tmp_path / "run"
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(run), "--no-progress"]) == 0
    first = load_checkpoint(newest_checkpoint(run))
    # Pretend the force curriculum had advanced, to see it carried over.
    first["env_curriculum"]["max_force_xy"] = 23.0
    save_checkpoint({k: v for k, v in first.items() if k not in ("format", "version")}, newest_checkpoint(run))
    assert train.main(["teacher", "--resume", str(run), "--iterations", "1", "--no-progress"]) == 0
    resumed = load_checkpoint(newest_checkpoint(run))
    assert newest_checkpoint(run).name == "checkpoint_000003.pt"
    assert resumed["completed_iterations"] == 3
    assert resumed["env_curriculum"]["max_force_xy"] >= 23.0
    assert resumed["total_timesteps"] > first["total_timesteps"]
    assert resumed["algorithm"]["optimizer_state_dict"]["state"]  # Adam moments carried on, not restarted


def test_init_from_starts_a_new_run_from_another_runs_checkpoint(tmp_path, capsys):
    source = tmp_path / "source"
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(source), "--no-progress"]) == 0
    start = newest_checkpoint(source)
    run = tmp_path / "fine_tune"
    arguments = ["teacher", "--preset", "smoke", "--run-dir", str(run), "--iterations", "1", "--no-progress"]
    assert train.main([*arguments, "--init-from", str(start)]) == 0
    tuned = load_checkpoint(newest_checkpoint(run))
    assert tuned["completed_iterations"] == load_checkpoint(start)["completed_iterations"] + 1
    assert yaml.safe_load((run / "config.yaml").read_text())["init_from"] == str(start.resolve())
    assert newest_checkpoint(source) == start  # the source run is left as it was
    other = ["teacher", "--variant", "sefa", "--preset", "smoke", "--run-dir", str(tmp_path / "sefa")]
    assert train.main([*other, "--init-from", str(start)]) == 2
    assert "not a teacher sefa run" in capsys.readouterr().err


def _actor_weights(checkpoint: dict) -> dict[str, torch.Tensor]:
    return {
        name: tensor
        for name, tensor in checkpoint["algorithm"]["actor_state_dict"].items()
        if name.startswith(("encoder.", "mlp."))
    }


def test_init_from_a_policy_takes_its_actor_and_warms_up_the_critic_alone(tmp_path, capsys):
    source = tmp_path / "source"
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(source), "--no-progress"]) == 0
    policy_file = source / "policy.pt"
    run = tmp_path / "fine_tune"
    arguments = [
        "teacher",
        "--preset",
        "smoke",
        "--run-dir",
        str(run),
        "--no-progress",
        "--init-from",
        str(policy_file),
    ]
    assert train.main([*arguments, "--iterations", "1", "--critic-warmup", "1", "--init-noise-std", "0.2"]) == 0
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["init_from"] == str(policy_file)
    assert config["critic_warmup_iterations"] == 1
    assert config["teacher"]["ppo"]["init_noise_std"] == 0.2
    warmed = load_checkpoint(newest_checkpoint(run))
    assert warmed["completed_iterations"] == 1  # a new run: the policy file carries no iteration count
    policy = load_policy_file(policy_file)
    expected = {f"encoder.{k}": v for k, v in policy.encoder.state_dict().items()}
    expected |= {f"mlp.{k}": v for k, v in policy.actor.state_dict().items()}
    actor = _actor_weights(warmed)
    assert actor.keys() == expected.keys()
    for name, tensor in expected.items():
        torch.testing.assert_close(actor[name], tensor, rtol=0, atol=0)  # frozen through the warm-up
    assert train.main(["teacher", "--resume", str(run), "--iterations", "1", "--no-progress"]) == 0
    moved = _actor_weights(load_checkpoint(newest_checkpoint(run)))
    assert any(not torch.equal(moved[name], tensor) for name, tensor in expected.items())  # PPO after the warm-up
    other = ["teacher", "--variant", "robust", "--preset", "smoke", "--run-dir", str(tmp_path / "robust")]
    assert train.main([*other, "--init-from", str(policy_file)]) == 2
    assert "is a paloco teacher, not robust" in capsys.readouterr().err
    assert train.main([*other, "--critic-warmup", "3"]) == 2
    assert "apply to --init-from a teacher policy only" in capsys.readouterr().err


def test_a_new_run_refuses_a_folder_that_holds_one_and_resume_needs_a_run(tmp_path, capsys):
    run = tmp_path / "run"
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(run), "--no-progress"]) == 0
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(run), "--no-progress"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert train.main(["teacher", "--resume", str(tmp_path / "nothing")]) == 2
    assert "no such folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert train.main(["teacher", "--resume", str(tmp_path / "empty")]) == 2
    assert "no config.yaml" in capsys.readouterr().err
    assert train.main(["teacher", "--preset", "nonesuch"]) == 2
    assert "no preset named 'nonesuch'" in capsys.readouterr().err


def test_checkpoints_are_atomic_and_safe_to_load(tmp_path):
    path = tmp_path / "checkpoint_000001.pt"
    save_checkpoint({"completed_iterations": 1, "weights": torch.ones(2)}, path)
    assert not list(tmp_path.glob(".*.tmp"))
    assert load_checkpoint(path)["completed_iterations"] == 1
    torch.save({"format": "something else"}, tmp_path / "checkpoint_000002.pt")
    with pytest.raises(CheckpointError, match="not a paloco_drake training checkpoint"):
        load_checkpoint(tmp_path / "checkpoint_000002.pt")

    class Evil:
        def __reduce__(self):
            return (print, ("this must never run",))

    torch.save({"format": "paloco_drake.checkpoint", "version": 1, "x": Evil()}, tmp_path / "evil.pt")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "evil.pt")


def test_export_from_a_checkpoint_gives_the_same_actions_as_the_saved_policy(tmp_path):
    run = tmp_path / "run"
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(run), "--no-progress"]) == 0
    assert export.main(["--run", str(run), "--out", str(tmp_path / "exported.pt")]) == 0
    saved, exported = load_policy_file(run / "policy.pt"), load_policy_file(tmp_path / "exported.pt")
    inputs = (torch.randn(3, 45), torch.randn(3, 30), torch.randn(3, 187), torch.randn(3, 28))
    torch.testing.assert_close(saved(*inputs), exported(*inputs), rtol=0, atol=0)


def test_gait_metrics_on_a_synthetic_trajectory():
    T, N = 4, 2
    valid = np.ones((T, N), dtype=bool)
    valid[3, 1] = False  # world 1 fell before the last sample
    contact = np.zeros((T, N, 4), dtype=bool)
    contact[:2, :, 0] = True  # foot 0 down half the time
    contact[:, :, 1] = True
    v_foot = np.zeros((T, N, 4, 2))
    v_foot[:, :, 1] = [0.3, 0.4]  # foot 1 slides at 0.5 m/s while down
    v_foot[2:, :, 0] = [1.0, 0.0]  # foot 0 swings fast while in the air: not slip
    np.testing.assert_allclose(duty_factors(contact, valid), [4 / 7, 1.0, 0.0, 0.0])
    assert foot_slip_speed(v_foot, contact, valid) == pytest.approx((0 * 4 + 0.5 * 7) / 11)
    heights = np.full((T, N), 0.3)
    heights[3, 1] = 0.0
    assert masked_mean(heights, valid) == pytest.approx(0.3)
    # One robot turns left, one right: the mean over all worlds is 0, each world's own mean is not.
    yaw_rates = np.array([[0.1, -0.2], [0.1, -0.2], [0.1, -0.2], [0.1, 5.0]])  # world 1's last sample is invalid
    assert masked_mean(yaw_rates, valid) == pytest.approx((0.4 - 0.6) / 7)
    assert mean_abs_per_world_mean(yaw_rates, valid) == pytest.approx((0.1 + 0.2) / 2)
    assert np.isnan(mean_abs_per_world_mean(yaw_rates, np.zeros((T, N), dtype=bool)))


@pytest.mark.slow
def test_evaluate_runs_a_teacher_and_prints_json(tmp_path, capsys):
    run = tmp_path / "run"
    assert train.main(["teacher", "--preset", "smoke", "--run-dir", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    arguments = [
        "--policy",
        str(run / "policy.pt"),
        "--preset",
        "smoke",
        "--num-envs",
        "4",
        "--duration",
        "1.0",
        "--settle",
        "0.2",
        "--json",
    ]
    assert evaluate.main(arguments) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in (
        "survival_rate",
        "mean_forward_velocity",
        "tracking_error_vx",
        "mean_trunk_height",
        "mean_foot_slip_speed",
        "duty_factor",
    ):
        assert key in figures
    assert len(figures["duty_factor"]) == 4
    assert evaluate.main(arguments) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == figures  # deterministic
    with pytest.raises(SystemExit) as exit_info:  # argument errors exit 2 from the parser, before any work
        evaluate.main(["--policy", str(run / "policy.pt"), "--constant-force", "0", "30", "0"])
    assert exit_info.value.code == 2
    assert "go together" in capsys.readouterr().err


def test_stage_config_rejects_unknown_keys_and_wrong_types(tmp_path):
    from paloco_drake.typed_yaml import ConfigError
    from training.stages.config import load_stage_config

    bad_key = tmp_path / "bad_key.yaml"
    bad_key.write_text("env:\n  num_envs: 8\nteacher:\n  ppo:\n    epochs: 3\n")
    with pytest.raises(ConfigError, match=r"teacher\.ppo\.epochs"):
        load_stage_config("teacher", bad_key)
    bad_type = tmp_path / "bad_type.yaml"
    bad_type.write_text("teacher:\n  iterations: many\n")
    with pytest.raises(ConfigError, match=r"teacher\.iterations: expected an integer"):
        load_stage_config("teacher", bad_type)
    bad_section = tmp_path / "bad_section.yaml"
    bad_section.write_text("trainer:\n  iterations: 3\n")
    with pytest.raises(ConfigError, match="unknown top-level key trainer"):
        load_stage_config("teacher", bad_section)
    _, cpu = load_stage_config("teacher", "cpu")
    assert cpu.networks.actor_hidden == (256, 128, 64)
    paper_env, paper = load_stage_config("teacher", "paper")
    assert paper.networks.actor_hidden == (512, 256, 128)
    assert paper_env.num_envs == 4096


def test_a_rolling_foot_does_not_slip_and_a_skidding_one_does():
    from paloco_drake.metrics import foot_bottom_velocity

    radius, rate = 0.023, 3.0
    w_WF = np.array([0.0, rate, 0.0])  # rolling forward (+x) about +y
    rolling = foot_bottom_velocity(np.array([rate * radius, 0.0, 0.0]), w_WF, radius)
    np.testing.assert_allclose(rolling, 0.0, atol=1e-15)
    skidding = foot_bottom_velocity(np.array([0.2, 0.1, 0.0]), np.zeros(3), radius)
    np.testing.assert_allclose(skidding, [0.2, 0.1, 0.0])


def _ignore_sigint_as_a_background_shell_does() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.slow
@pytest.mark.parametrize("stop_signal", [signal.SIGTERM, signal.SIGINT])
def test_a_background_run_stops_on_a_signal_with_a_checkpoint_it_can_resume(stop_signal, tmp_path):
    """`kill` (SIGTERM), or SIGINT in a `nohup ... &` job that ignores it, ends training like Ctrl-C."""
    run = tmp_path / "run"
    command = [sys.executable, "-m", "training.train", "teacher", "--preset", "smoke", "--run-dir", str(run)]
    command += ["--iterations", "100000", "--no-progress"]
    # The child's output goes to a file, not a pipe: a pipe nobody reads while polling could fill and stall it.
    console = tmp_path / "console.log"
    with console.open("w") as console_file:
        process = subprocess.Popen(
            command,
            cwd=REPOSITORY_ROOT,
            preexec_fn=_ignore_sigint_as_a_background_shell_does,
            stdout=console_file,
            stderr=subprocess.STDOUT,
        )
        try:
            deadline = time.time() + 120.0
            while newest_checkpoint(run) is None or newest_checkpoint(run).name < "checkpoint_000002.pt":
                assert process.poll() is None, console.read_text()
                assert time.time() < deadline, "no checkpoint within 120 s"
                time.sleep(0.2)
            process.send_signal(stop_signal)
            process.wait(timeout=60.0)
        finally:
            process.kill()
    output = console.read_text()
    assert process.returncode == 130, output
    assert "interrupted; the last checkpoint" in output
    stopped = load_checkpoint(newest_checkpoint(run))
    assert stopped["completed_iterations"] >= 2
    assert train.main(["teacher", "--resume", str(run), "--iterations", "1", "--no-progress"]) == 0
    assert load_checkpoint(newest_checkpoint(run))["completed_iterations"] == stopped["completed_iterations"] + 1
