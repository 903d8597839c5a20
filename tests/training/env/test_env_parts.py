"""The named parts of the env's step, each alone: curricula, gait tracker, history ring, kick clock."""

import numpy as np
import pytest
import torch

from paloco_drake.observation import initial_history, push_history
from training.env.config import load_env_config
from training.env.curricula import Curricula
from training.env.gait import GaitTracker
from training.env.observations import HistoryRing
from training.env.perturbation import KickClock


def _curricula(num_worlds: int = 4, **overrides) -> Curricula:
    config = load_env_config("smoke", overrides)
    return Curricula(config, np.random.default_rng(0), num_worlds)


def test_curricula_decide_on_the_mean_of_every_episode_of_the_interval():
    curricula = _curricula(terrain={"mode": "flat"}, perturbation={"curriculum_interval": 0.06})  # 3 steps
    assert curricula.check_interval_steps == 3 and curricula.max_force_xy == 5.0
    no = np.array([False])
    curricula.tick()
    curricula.end_episodes(np.array([0]), no, no, np.array([0.7]))
    curricula.tick()
    assert not curricula.check_due  # 2 of 3 steps
    curricula.end_episodes(np.array([1]), no, no, np.array([1.0]))
    curricula.tick()
    assert curricula.check_due
    decision = curricula.decide()
    assert decision.mean_tracking == pytest.approx(0.85) and not decision.start_terrain
    assert curricula.max_force_xy == 5.0  # 0.85 is not above the 0.85 threshold
    assert not curricula.check_due and curricula.steps_since_check == 0
    for _ in range(3):
        curricula.tick()
    assert not curricula.check_due  # no episode ended in this interval: nothing to decide on
    curricula.end_episodes(np.array([2, 3]), np.array([True, True]), np.array([False, False]), np.array([0.9, 0.9]))
    assert curricula.decide().mean_tracking == pytest.approx(0.9)
    assert curricula.max_force_xy == pytest.approx(8.0)  # + the smoke preset's 3 N increment


def test_curricula_end_flat_pretraining_and_hold_the_force_until_then():
    curricula = _curricula(
        terrain={"mode": "flat_then_curriculum"},
        perturbation={"curriculum_interval": 0.02, "hold_until_terrain": True},
    )
    assert curricula.in_flat_pretraining and not curricula.force_curriculum_running
    curricula.tick()
    curricula.end_episodes(np.array([0]), np.array([True]), np.array([False]), np.array([0.95]))
    decision = curricula.decide()
    assert decision.start_terrain and curricula.max_force_xy == 5.0  # held
    curricula.terrain_active = True  # what the env does on start_terrain
    assert curricula.force_curriculum_running and not curricula.in_flat_pretraining


def test_terrain_levels_move_only_on_the_tiles_and_survive_a_state_round_trip():
    curricula = _curricula(num_worlds=3)  # the smoke preset's tiles from the start, levels 0..1 of 2
    curricula.terrain_levels[:] = [0, 1, 1]
    # World 0 timed out tracking well (up), world 1 fell (down), world 2 timed out tracking poorly (down).
    curricula.end_episodes(
        np.array([0, 1, 2]), np.array([True, False, True]), np.array([False, True, False]), np.array([0.9, 0.9, 0.1])
    )
    np.testing.assert_array_equal(curricula.terrain_levels, [1, 0, 0])
    state = curricula.state_dict()
    other = _curricula(num_worlds=3)
    other.load_state_dict(state)
    np.testing.assert_array_equal(other.terrain_levels, [1, 0, 0])
    assert other.state_dict()["interval_episodes"] == 3 and other.max_force_xy == curricula.max_force_xy
    flat = _curricula(num_worlds=2, terrain={"mode": "flat"})
    before = flat.terrain_levels.copy()
    flat.end_episodes(np.array([0, 1]), np.array([True, True]), np.array([False, False]), np.array([1.0, 1.0]))
    np.testing.assert_array_equal(flat.terrain_levels, before)


def test_gait_tracker_air_time_touchdown_and_duty_factor():
    gait = GaitTracker(num_worlds=1, policy_time_step=0.02, contact_force_threshold=1.0, duty_time_constant=1.0)
    up, down = np.zeros((1, 4, 3)), np.zeros((1, 4, 3))
    down[0, 0, 2] = 30.0  # front-right foot on the ground
    for _ in range(5):
        step = gait.update(up)
    assert not step.first_contact.any()
    np.testing.assert_allclose(gait.feet_air_time[0], 0.1)
    step = gait.update(down)
    assert step.first_contact[0].tolist() == [True, False, False, False]
    np.testing.assert_allclose(step.air_time_at_touchdown[0], [0.12, 0.0, 0.0, 0.0])
    assert gait.feet_air_time[0, 0] == 0.0 and gait.feet_air_time[0, 1] == pytest.approx(0.12)
    # Duty factor: an exponential average with rate dt / tau; 5 steps in the air, one on the ground.
    expected = 0.5 * 0.98**6 + 0.02
    assert gait.foot_duty_average[0, 0] == pytest.approx(expected)
    gait.reset(np.array([0]))
    assert gait.foot_duty_average[0].tolist() == [0.5] * 4 and not gait.feet_air_time.any()


def test_history_ring_equals_the_reference_history_across_wraps_and_resets():
    rng = np.random.default_rng(1)
    ring = HistoryRing(num_worlds=2)
    reference = [None, None]
    returned = []
    for step in range(500):  # several wraps of the 200-slot buffer
        observation = torch.from_numpy(rng.normal(size=(2, 45)).astype(np.float32))
        reset = {0: np.array([0, 1]), 123: np.array([0])}.get(step, np.array([], dtype=int))
        history = ring.push(observation, reset)
        for world in range(2):
            if world in reset:
                reference[world] = initial_history(observation[world].numpy())
            else:
                reference[world] = push_history(reference[world], observation[world].numpy())
            np.testing.assert_array_equal(history[world].numpy(), reference[world])
        returned.append((step, history, [r.copy() for r in reference]))
    # A window returned 50 steps ago is still intact (rsl_rl reads it one step later).
    step, history, expected = returned[-51]
    np.testing.assert_array_equal(history[1].numpy(), expected[1])


def test_kick_clock_kicks_every_interval_after_its_phase():
    clock = KickClock(interval_steps=4, phase=np.array([0, 1, 3]))
    due = []
    for _ in range(9):
        due.append(clock.due().tolist())
        clock.advance()
    # World 0 first at step 4; world 1 (phase 1) at 3 and 7; world 2 (phase 3) at 1 and 5.
    assert [step for step, flags in enumerate(due) if flags[0]] == [4, 8]
    assert [step for step, flags in enumerate(due) if flags[1]] == [3, 7]
    assert [step for step, flags in enumerate(due) if flags[2]] == [1, 5]
    assert not KickClock(0, np.zeros(2, dtype=int)).due().any()  # interval 0: no kicks


def test_a_warm_started_stage_holds_the_terrain_levels_for_a_while():
    curricula = _curricula(num_worlds=2, terrain={"warm_start_hold": 0.04})  # 2 policy steps
    curricula.terrain_levels[:] = [1, 0]
    curricula.hold_terrain_levels()
    fell, timed_out = np.array([True, False]), np.array([False, True])
    curricula.end_episodes(np.array([0, 1]), timed_out, fell, np.array([0.1, 0.95]))
    np.testing.assert_array_equal(curricula.terrain_levels, [1, 1])  # the fall kept its level; promotion went on
    assert curricula.state_dict()["demotion_hold_steps"] == 2
    curricula.tick()
    curricula.tick()
    curricula.end_episodes(np.array([0]), np.array([False]), np.array([True]), np.array([0.1]))
    assert curricula.terrain_levels[0] == 0  # the hold is over
