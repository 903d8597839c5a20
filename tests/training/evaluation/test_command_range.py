"""training.evaluation.command_range: each command held in its own worlds, each non-zero component judged within
the tolerance, and a policy that does not follow (stands still, or reads another yaw rate) judged as not following."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from broken_policies import Turn

from paloco_drake.observation import OBSERVATION_SCALES, OBSERVATION_SLICES
from paloco_drake.policies import load_policy
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.evaluation.command_range import COMMAND_GRID, command_range, main
from training.evaluation.protocols import evaluation_env_config


def test_held_commands_survive_resets_and_the_resampling_and_reach_the_observation():
    config = evaluation_env_config(load_env_config("smoke"), 3, 0.2, (0.0, 0.0, 0.0), 0)
    # Resampled every 0.1 s within the 0.2 s episodes (to the config's zero command, were the commands not held).
    config = replace(config, commands=replace(config.commands, resampling_time=0.1))
    env = Go1MujocoEnv(config)
    held = np.array([[1.0, 0.0, 0.0], [0.0, -0.5, 0.0], [0.0, 0.0, 1.0]])
    try:
        env.hold_commands(held)
        commands = OBSERVATION_SLICES["command"]
        np.testing.assert_allclose(
            env.get_observations()["policy"][:, commands].numpy(), held * OBSERVATION_SCALES[commands], rtol=1e-6
        )
        for _ in range(3 * env.max_episode_length):  # every world reset by the time limit, and resampled, twice
            env.step(torch.zeros(3, 12))
            np.testing.assert_array_equal(env.commands, held)
        with pytest.raises(ValueError, match="hold_commands needs"):
            env.hold_commands(held[:2])
    finally:
        env.close()


def test_a_command_held_without_a_rebuild_reaches_the_next_observation_and_no_history_twice():
    """A command changed between two policy steps (a heading hold's): the current observation and H_t stay as they
    are, and the next step's observation carries the command, with one new o_t in H_t."""
    config = evaluation_env_config(load_env_config("smoke"), 2, 1.0, (0.0, 0.0, 0.0), 0)
    env = Go1MujocoEnv(config)
    held = np.array([[1.0, 0.0, 0.3], [0.5, 0.0, -0.3]])
    commands = OBSERVATION_SLICES["command"]
    try:
        before = {name: value.clone() for name, value in env.get_observations().items()}
        env.hold_commands(held, rebuild_observation=False)
        for name, value in env.get_observations().items():
            torch.testing.assert_close(value, before[name], rtol=0, atol=0)
        after, *_ = env.step(torch.zeros(2, 12))
        np.testing.assert_allclose(after["policy"][:, commands].numpy(), held * OBSERVATION_SCALES[commands], rtol=1e-6)
        # H_t moved on by one o_t: its newest entry is this observation, the one before it the previous one.
        torch.testing.assert_close(after["history"][:, -1], after["policy"], rtol=0, atol=0)
        torch.testing.assert_close(after["history"][:, -2], before["policy"], rtol=0, atol=0)
    finally:
        env.close()


GRID = ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.5))


@pytest.fixture(scope="module")
def cpu_config():
    return load_env_config("cpu")


def _figures(policy, config):
    return command_range(policy, config, commands=GRID, worlds_per_command=2, duration=5.0, settle=2.0)


@pytest.mark.slow
def test_the_shipped_teacher_follows_a_walk_a_turn_and_both(cpu_config):
    figures = _figures(load_policy("paloco_teacher"), cpu_config)
    assert figures["commands"] == 3
    for row in figures["per_command"]:
        assert row["survival_rate"] == 1.0
        assert set(row["within"]) == {axis for axis, c in zip(("vx", "vy", "wz"), row["command"]) if c != 0}
    assert figures["per_command"][0]["within"] == {"vx": True}


@pytest.mark.slow
def test_standing_still_follows_nothing_and_a_wrong_yaw_rate_fails_only_the_turns(cpu_config):
    standing = _figures(load_policy("default_pose"), cpu_config)
    assert standing["commands_followed"] == 0 and not standing["all_followed"]
    assert standing["lowest_ratio"] < 0.2
    # Reads a yaw-rate command of 0 whatever it is given: it walks, and does not turn.
    straight = _figures(Turn(load_policy("paloco"), yaw_rate=0.0), cpu_config)
    rows = straight["per_command"]
    assert rows[0]["within"] == {"vx": True}
    assert rows[1]["within"] == {"wz": False} and rows[2]["within"]["wz"] is False


def test_the_grid_spans_the_joystick_range_on_every_axis_and_both_signs():
    grid = np.asarray(COMMAND_GRID)
    for axis in range(3):
        assert grid[:, axis].max() == 1.0 and grid[:, axis].min() == -1.0


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--worlds-per-command", "0"], "--worlds-per-command must be at least 1"),
        (["--duration", "1", "--settle", "2"], "--duration must exceed --settle"),
        (["--tolerance", "nan"], "expected a finite number"),
        (["--tolerance", "1.5"], "--tolerance must be a fraction"),
        (["--seed", "-1"], "--seed must be in [0, 2^32)"),
    ],
)
def test_bad_arguments_are_one_line_errors_before_any_work(arguments, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--policy", "paloco", *arguments])
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and message in error[0]


def test_an_unknown_policy_is_a_one_line_error(capsys):
    assert main(["--policy", "no_such_policy"]) == 2
    assert "no_such_policy" in capsys.readouterr().err
