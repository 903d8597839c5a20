"""``python -m paloco_drake.evaluate``: the protocols, determinism, and clear errors before any work."""

import json
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from paloco_drake.evaluate import Protocol, evaluate, hit_times, main, trial_scenario, wilson_interval
from paloco_drake.scene import terrain_height_and_normal


def test_same_seed_same_numbers_and_another_seed_other_hits():
    protocol = Protocol("lateral_impulse", impulse=16.6)
    first = evaluate("paloco", protocol, trials=1, seed=5)
    again = evaluate("paloco", protocol, trials=1, seed=5)
    assert first == again
    assert first["per_trial"][0]["success"] and first["lateral_offset"] > 0.1  # the hit moved the robot
    # LO's parts: this trial barely turns (0.04 rad), so the slide in its own frame is most of its LO (0.30 of 0.36 m).
    assert 0.7 * first["lateral_offset"] < first["lateral_slide"] <= first["lateral_offset"]
    assert abs(first["heading_change"]) < 0.1 and first["per_trial"][0]["heading_change"] == first["heading_change"]
    np.testing.assert_array_equal(hit_times(protocol, 3, 5), hit_times(protocol, 3, 5))
    assert not np.array_equal(hit_times(protocol, 3, 5), hit_times(protocol, 3, 6))
    times = hit_times(protocol, 200, 0)
    assert times.min() >= 4.0 and times.max() < 5.0  # 1 s standing, 3 s walking, then a 1 s spread


def test_each_protocol_builds_its_trial():
    walk = trial_scenario(Protocol("walk"), 0.5)
    assert walk.force_windows == () and walk.pendulum is None and walk.command_schedule[1][0] == 1.5
    kick = trial_scenario(Protocol("lateral_impulse", impulse=16.6), 4.2)
    (window,) = kick.force_windows
    assert (window.start, window.duration, window.frame) == (4.2, 0.1, "heading")
    np.testing.assert_allclose(window.force, (0.0, 166.0, 0.0))
    assert kick.duration == pytest.approx(4.2 + 5.1)
    pendulum = trial_scenario(Protocol("pendulum", pendulum_mass=4.6), 4.5)
    assert pendulum.pendulum.hit_time == 4.5 and pendulum.pendulum.pendulum.bob_mass == 4.6
    force = trial_scenario(Protocol("constant_force", force=(0.0, 30.0, 0.0), force_window=(3.0, 6.0)), 0.25)
    (window,) = force.force_windows
    assert (window.start, window.duration, window.force) == (4.25, 3.0, (0.0, 30.0, 0.0))
    slope = trial_scenario(Protocol("walk", terrain="slope"), 0.0)
    assert slope.terrain.ground_pitch == pytest.approx(np.radians(5.0))
    down = trial_scenario(Protocol("walk", terrain="slope", slope_degrees=-20.0), 0.0)
    assert down.terrain.ground_pitch == pytest.approx(np.radians(-20.0))
    steps = trial_scenario(Protocol("walk", terrain="stairs"), 0.0).terrain
    heights, _ = terrain_height_and_normal(
        steps, np.array([[2.0, 0.0], [2.6, 0.0], [5.0, 0.0], [6.5, 0.0], [20.0, 1.9]])
    )
    np.testing.assert_allclose(heights, [0.0, 0.05, 0.45, 0.5, 0.5], atol=1e-9)  # 10 steps up to a platform
    tall = trial_scenario(Protocol("walk", terrain="stairs", step_height=0.08), 0.0).terrain
    np.testing.assert_allclose(terrain_height_and_normal(tall, np.array([[5.45, 0.0]]))[0], [0.8], atol=1e-9)
    damped = trial_scenario(Protocol("walk", joint_damping=2.0), 0.0)
    assert damped.joint_damping == 2.0


def test_the_wilson_interval_by_hand():
    low, high = wilson_interval(18, 20)
    assert low == pytest.approx(0.6990, abs=1e-4) and high == pytest.approx(0.9721, abs=1e-4)
    assert wilson_interval(20, 20)[1] == 1.0


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--protocol", "pendulum"], "the pendulum protocol needs --pendulum-mass"),
        (["--protocol", "walk", "--impulse", "16.6"], "the walk protocol takes no --impulse"),
        (["--protocol", "lateral_impulse", "--impulse", "nan"], "--impulse nan N s is outside"),
        (["--protocol", "lateral_impulse", "--impulse", "1e9"], "is outside [0, 100.0]"),
        (["--protocol", "pendulum", "--pendulum-mass", "-2"], "bob_mass must be positive"),
        (["--protocol", "constant_force", "--force", "0", "30", "0"], "--force-window goes with"),
        (["--protocol", "constant_force", "--force", "0", "inf", "0", "--force-window", "1", "2"], "must be finite"),
        (["--protocol", "walk", "--command", "nan", "0", "0"], "command vx = nan"),
        (["--protocol", "walk", "--trials", "0"], "--trials must be between 1"),
        (["--protocol", "walk", "--seed", "-1"], "--seed must be a non-negative integer"),
        (["--protocol", "walk", "--jobs", "0"], "--jobs must be between 1 and 256, got 0"),
        (["--protocol", "walk", "--policy", "/nowhere.pt"], "not found"),
        (["--protocol", "walk", "--step-height", "0.05"], "--step-height goes with --terrain stairs"),
        (["--protocol", "walk", "--terrain", "stairs", "--step-height", "nan"], "--step-height nan m is outside"),
        (["--protocol", "walk", "--terrain", "slope", "--slope-degrees", "60"], "--slope-degrees 60.0 is outside"),
        (["--protocol", "walk", "--slope-degrees", "10"], "--slope-degrees goes with --terrain slope"),
        (["--protocol", "walk", "--joint-damping", "-1"], "--joint-damping -1.0 N m s/rad is outside"),
        (["--protocol", "walk", "--hold-heading", "--command", "1", "0", "0.5"], "give --command VX VY 0"),
    ],
)
def test_bad_input_is_a_one_line_error_before_any_trial(arguments, message, capsys):
    if "--policy" not in arguments:
        arguments = [*arguments, "--policy", "paloco"]
    assert main(arguments) == 2
    captured = capsys.readouterr()
    assert message in captured.err
    assert len(captured.err.strip().splitlines()) == 1
    assert "trial 1/" not in captured.err  # no progress line: nothing ran


def test_a_policy_with_nan_weights_is_refused(tmp_path, capsys):
    import torch

    from paloco_drake.policies import save_policy
    from paloco_drake.policy.student import StudentPolicy

    module = StudentPolicy(latent_dim=4, history_hidden=(8,), actor_hidden=(8,))
    path = tmp_path / "inf.pt"
    save_policy(module, "student", module.policy_kwargs(), path)
    payload = torch.load(path, weights_only=True)  # made around save_policy, which refuses non-finite weights
    payload["state_dict"]["actor.2.bias"][3] = float("inf")
    torch.save(payload, path)
    assert main(["--policy", str(path), "--protocol", "walk", "--trials", "1"]) == 2
    assert "weights actor.2.bias hold NaN or infinite values" in capsys.readouterr().err


def test_the_pendulum_protocol_reports_the_delivered_impulse(capsys):
    assert (
        main(["--policy", "paloco", "--protocol", "pendulum", "--pendulum-mass", "2.2", "--trials", "1", "--json"]) == 0
    )
    figures = json.loads(capsys.readouterr().out)
    for key in (
        "success_rate",
        "lateral_offset",
        "recovery_time",
        "height_offset",
        "mean_forward_velocity",
        "mean_yaw_rate",
        "delivered_impulse",
        "per_trial",
    ):
        assert key in figures
    (trial,) = figures["per_trial"]
    assert 5.0 < trial["delivered_impulse"] < 16.0  # between the free-body inelastic and the wall-elastic bounds
    assert trial["hit_time"] - 0.05 < trial["contact_start_time"] < trial["hit_time"] + 0.01


def test_a_stairs_trial_reports_whether_the_robot_reached_the_top():
    from paloco_drake.evaluate import run_trial
    from paloco_drake.policies import load_policy

    # The heading held: under the open-loop command the shipped paloco turns at about -0.09 rad/s here and ends
    # upright 3.6 m to the right of the platform, which is not the top.
    protocol = Protocol("walk", terrain="stairs", step_height=0.03, hold_heading=True)
    climbed = run_trial(load_policy("paloco"), protocol, 0.0)
    assert climbed["reached_top"] and not climbed["fell"] and climbed["final_x"] > 6.0 and abs(climbed["final_y"]) < 2
    stood = run_trial(load_policy("default_pose"), protocol, 0.0)
    assert not stood["reached_top"] and stood["final_x"] < 1.0


def test_the_top_of_the_stairs_is_on_the_platform_not_beside_it():
    from paloco_drake.evaluate import STAIR_WIDTH, reached_stairs_top, stairs_end_x

    past = stairs_end_x() + 1.0
    assert reached_stairs_top(False, np.array([past, 0.4 * STAIR_WIDTH, 0.8]))
    assert not reached_stairs_top(True, np.array([past, 0.0, 0.8]))  # fell
    assert not reached_stairs_top(False, np.array([stairs_end_x(), 0.0, 0.8]))  # on the last step
    # Walked off the side and along the ground next to the platform: as far, but not on top.
    assert not reached_stairs_top(False, np.array([past, 0.6 * STAIR_WIDTH, 0.3]))
    assert not reached_stairs_top(False, np.array([past, -0.6 * STAIR_WIDTH, 0.3]))


def test_a_held_heading_trial_builds_its_hold_and_logs_the_held_command():
    from paloco_drake.evaluation import build_evaluation_diagram
    from paloco_drake.policies import load_policy
    from paloco_drake.systems.heading_hold import HEADING_HOLD_GAIN

    protocol = Protocol("walk", terrain="stairs", hold_heading=True)
    scenario = trial_scenario(protocol, 0.0)
    assert scenario.heading_hold_gain == HEADING_HOLD_GAIN
    assert trial_scenario(Protocol("walk", terrain="stairs"), 0.0).heading_hold_gain is None
    evaluation = build_evaluation_diagram(scenario, load_policy("default_pose"))
    context = evaluation.diagram.CreateDefaultContext()
    plant, trunk = evaluation.scene.plant, evaluation.scene.trunk
    yaw = 0.4  # turned left of the start heading: the hold steers right, at the gain
    pose = RigidTransform(RotationMatrix.MakeZRotation(yaw), [0.0, 0.0, 0.3])
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(context), trunk, pose)
    observation_context = evaluation.observation.GetMyContextFromRoot(context)
    command = evaluation.observation.get_command_input_port().Eval(observation_context)
    np.testing.assert_allclose(command[2], -HEADING_HOLD_GAIN * yaw, atol=1e-9)
    logged = evaluation.loggers["command"]
    assert logged.get_input_port().Eval(logged.GetMyContextFromRoot(context))[2] == pytest.approx(command[2])


def test_the_first_strike_on_trunk_figures_leave_out_the_trials_struck_on_a_leg():
    from paloco_drake.evaluate import first_strike_on_trunk_figures

    def trial(on_trunk, success, lateral_offset, recovery_time):
        return {
            "first_strike_on_trunk": on_trunk,
            "success": success,
            "lateral_offset": lateral_offset,
            "recovery_time": recovery_time,
            "height_offset": 0.0,
        }

    trials = [trial(True, True, 0.2, 0.3), trial(True, False, 2.0, float("nan")), trial(False, True, 0.8, 0.9)]
    figures = first_strike_on_trunk_figures(trials)
    assert figures["success_rate_first_strike_on_trunk"] == pytest.approx(0.5)
    assert figures["lateral_offset_first_strike_on_trunk"] == pytest.approx(0.2)  # the fall's LO is not counted
    assert figures["recovery_time_first_strike_on_trunk"] == pytest.approx(0.3)
    none = first_strike_on_trunk_figures([trial(False, True, 0.8, 0.9)])
    assert all(math.isnan(value) for value in none.values())
