"""Hits through the force channel: a kick's pulse is a horizontal world-frame force on the trunk, of the intended
impulse and duration, and F_t records it in the trunk frame, as the evaluation's hits are recorded."""

import numpy as np
import pytest
import torch

from paloco_drake.rotations import rotation_matrix_from_quaternion
from paloco_drake.typed_yaml import ConfigError
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.env.perturbation import sample_force_pulses

MAX_IMPULSE = 35.0
PULSE_S = 0.1


def _env() -> Go1MujocoEnv:
    config = load_env_config(
        "smoke",
        {
            "num_envs": 6,
            "episode_length": 20.0,
            "terrain": {"mode": "flat"},
            "noise": {"noise_level": 0.0},
            "perturbation": {
                "kick_interval": 0.5,
                "kick_max_angular_velocity": [0.0, 0.0, 0.0],
                # Fmax at its limit: the pulses' full range; no constant force (force_z 0, window empty).
                "max_force_xy_start": 60.0,
                "max_force_xy_limit": 60.0,
                "force_z": 0.0,
                "window": [0.0, 0.0],
                "pulse_max_impulse_xy": MAX_IMPULSE,
                "pulse_duration": PULSE_S,
            },
        },
    )
    return Go1MujocoEnv(config)


def test_a_kick_pulse_reaches_f_t_with_its_magnitude_duration_and_frame():
    env = _env()
    pulse_steps = int(round(PULSE_S / env.dt))
    assert pulse_steps == 5
    applied, episode_steps = [], []
    for _ in range(60):
        env.step(torch.zeros(env.num_envs, 12))
        R_WB = rotation_matrix_from_quaternion(np.asarray(env.qpos[:, 3:7]))
        applied.append(np.array(env.applied_force_W))
        # F_t's newest entry against the applied world force rotated into the trunk frame.
        np.testing.assert_allclose(env.force_history_B[:, -1], np.einsum("nji,nj->ni", R_WB, applied[-1]), atol=1e-9)
        episode_steps.append(np.array(env.episode_step_count))
    applied, episode_steps = np.stack(applied), np.stack(episode_steps)  # (steps, worlds, 3), (steps, worlds)
    assert np.all(applied[..., 2] == 0.0)  # horizontal in the world
    seen = 0
    for world in range(env.num_envs):
        magnitude = np.linalg.norm(applied[:, world, :2], axis=-1)
        on = np.flatnonzero(magnitude > 0)
        assert on.size > 0
        # Runs of constant force, each pulse_steps long, unless the episode ended during one.
        runs = np.split(on, np.flatnonzero(np.diff(on) > 1) + 1)
        for run in runs:
            values = applied[run, world]
            assert np.all(values == values[0])
            impulse = np.linalg.norm(values[0, :2]) * PULSE_S
            assert 0.0 < impulse <= MAX_IMPULSE
            # A run that ends before the record does and within one episode (no reset during it or right after).
            if run[-1] + 1 < len(applied) and np.all(np.diff(episode_steps[run[0] : run[-1] + 2, world]) == 1):
                assert len(run) == pulse_steps
                seen += 1
    assert seen > 0


def test_pulse_draws_cover_the_impulse_range_in_every_direction():
    forces = sample_force_pulses(np.random.default_rng(0), 20000, MAX_IMPULSE, PULSE_S)
    impulse = np.linalg.norm(forces[:, :2], axis=1) * PULSE_S
    assert impulse.max() <= MAX_IMPULSE and impulse.max() > 0.99 * MAX_IMPULSE
    assert np.mean(impulse) == pytest.approx(MAX_IMPULSE / 2, rel=0.02)
    heading = np.arctan2(forces[:, 1], forces[:, 0])
    assert np.histogram(heading, bins=8, range=(-np.pi, np.pi))[0].min() > 2000
    assert np.all(forces[:, 2] == 0.0)


def test_pulses_scale_with_the_force_curriculum():
    env = _env()
    env.curricula.max_force_xy = 6.0  # a tenth of the 60 N limit: pulses up to 3.5 N s
    largest = 0.0
    for _ in range(60):
        env.step(torch.zeros(env.num_envs, 12))
        largest = max(largest, float(np.max(np.linalg.norm(env.applied_force_W[:, :2], axis=1))))
    assert 0.0 < largest * PULSE_S <= MAX_IMPULSE / 10 + 1e-9


def test_pulses_need_a_force_curriculum_to_scale_with_and_kicks_to_start_them():
    with pytest.raises(ConfigError, match="pulse_max_impulse_xy.*max_force_xy_limit"):
        load_env_config(
            "smoke",
            {"perturbation": {"pulse_max_impulse_xy": 10.0, "max_force_xy_start": 0.0, "max_force_xy_limit": 0.0}},
        )
    with pytest.raises(ConfigError, match="pulse_max_impulse_xy.*kick_interval"):
        load_env_config("smoke", {"perturbation": {"pulse_max_impulse_xy": 10.0, "kick_interval": 0.0}})
