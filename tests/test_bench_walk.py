"""The bench's walking reference (paloco_drake.bench): the plant alone, stepped from each recorded state of a
PA-LOCO walk under its recorded torque, reproduces the walk's next states: it is the same trajectory's physics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from paloco_drake import bench


@pytest.fixture(scope="module")
def recording() -> bench.WalkRecording:
    return bench.record_walk(1.5)


def test_the_plant_alone_replays_the_recorded_walk(recording):
    replayed, wall = bench.replay_walk(recording)
    assert replayed.shape == recording.states[1:].shape and wall > 0.0
    np.testing.assert_allclose(replayed, recording.states[1:], rtol=0.0, atol=1e-12)
    moved = recording.states[-1] - recording.states[0]
    assert moved[4] > 0.3  # p_WB x: the recording walked (x = [q_WB, p_WB, ...]), it did not stand still


def test_a_torque_one_step_off_does_not_replay(recording):
    shifted = bench.WalkRecording(recording.states, np.roll(recording.torques, 1, axis=0), recording.time_step)
    replayed, _ = bench.replay_walk(shifted)
    assert np.abs(replayed - recording.states[1:]).max() > 1e-3


@pytest.mark.slow
def test_the_bench_prints_the_walk_reference_the_overhead_and_the_profile(capsys):
    assert bench.main(["--duration", "1.5", "--repeats", "1", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["loop_overhead"] == pytest.approx(figures["full_loop_rtf"] / figures["plant_walk_rtf"])
    assert "simulator and plant (C++)" in figures["loop_profile"]
    assert any(name.startswith("student_controller.py") for name in figures["loop_profile"])
    # Each share is printed to 4 decimals, so their sum may pass 1 by half a unit of the last place per share.
    shares = figures["loop_profile"].values()
    assert sum(shares) <= 1.0 + 0.5e-4 * len(shares) + 1e-9
