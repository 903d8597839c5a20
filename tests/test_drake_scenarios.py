"""Scenarios from code and from YAML, the terrain under the trunk, and the fall test against the local ground."""

import numpy as np
import pytest
import yaml

from paloco_drake.evaluation import has_fallen
from paloco_drake.scenarios import SCENARIOS, load_scenario, make_scenario, scenario_from_dict
from paloco_drake.scene import SceneTerrain, TerrainBox, stairs, terrain_height_and_normal
from paloco_drake.typed_yaml import ConfigError, to_plain

SLOPE_YAML = """
name: push_on_slope
description: walk down a slope and take a push from the right
duration: 6.0
command_schedule: [[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0]]
force_windows:
  - {start: 3.0, duration: 0.1, force: [0.0, 166.0, 0.0], frame: body}
random_pushes: {seed: 4, force: [10.0, 20.0]}
terrain:
  ground_pitch: -0.1
  boxes:
    - {name: step, size: [0.5, 2.0, 0.1], position: [2.0, 0.0, 0.05]}
"""


def test_a_scenario_loads_from_yaml_with_every_type(tmp_path):
    path = tmp_path / "slope.yaml"
    path.write_text(SLOPE_YAML)
    scenario = load_scenario(path)
    assert scenario.duration == 6.0 and isinstance(scenario.duration, float)
    assert scenario.command_schedule == ((0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0, 0.0))
    (window,) = scenario.force_windows
    assert window.frame == "body" and window.force == (0.0, 166.0, 0.0)
    assert scenario.random_pushes.seed == 4 and scenario.random_pushes.force == (10.0, 20.0)
    assert scenario.random_pushes.interval == (2.0, 4.0)  # defaults kept
    assert scenario.terrain.boxes[0] == TerrainBox("step", (0.5, 2.0, 0.1), (2.0, 0.0, 0.05))
    # The random pushes are drawn once, up front, and the scheduled window comes first.
    assert scenario.all_force_windows[0] == window
    assert scenario.all_force_windows == scenario.all_force_windows
    assert len(scenario.all_force_windows) > 1


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_coded_scenario_round_trips_through_yaml(name):
    scenario = make_scenario(name)
    assert scenario_from_dict(yaml.safe_load(yaml.safe_dump(to_plain(scenario)))) == scenario


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(durration=3.0), "unknown key scenario.durration in Scenario"),
        (lambda d: d.update(duration="long"), "scenario.duration: expected a number, got 'long' (str)"),
        (lambda d: d.update(duration=float("nan")), "scenario.duration: expected a finite number"),
        (lambda d: d.update(duration=-1.0), "the duration must be positive"),
        (lambda d: d["force_windows"][0].update(frame="trunk"), "scenario.force_windows[0]: force frame must be"),
        (
            lambda d: d["force_windows"][0].update(force=[1.0, 2.0]),
            "scenario.force_windows[0].force: expected a list of 3",
        ),
        (lambda d: d["terrain"].update(pitch=0.1), "unknown key scenario.terrain.pitch"),
        (lambda d: d["terrain"]["boxes"][0].update(size=[1, 2, True]), "scenario.terrain.boxes[0].size[2]"),
        (lambda d: d["random_pushes"].update(seed=1.5), "scenario.random_pushes.seed: expected an integer"),
        (lambda d: d.pop("duration"), "missing key scenario.duration in Scenario"),
        (lambda d: d.update(heading_hold_gain=0.0), "heading_hold_gain must be positive and finite"),
        (
            lambda d: d.update(heading_hold_gain=0.5, command_schedule=[[0.0, 1.0, 0.0, 0.3]]),
            "heading_hold_gain steers wz; the schedule's wz must be 0",
        ),
    ],
)
def test_bad_yaml_is_a_one_line_error_naming_the_field(edit, message):
    data = yaml.safe_load(SLOPE_YAML)
    edit(data)
    with pytest.raises(ConfigError) as error:
        scenario_from_dict(data)
    assert message in str(error.value)
    assert len(str(error.value).splitlines()) == 1


def test_unreadable_or_malformed_files_are_named(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_scenario(tmp_path / "missing.yaml")
    (tmp_path / "bad.yaml").write_text("name: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_scenario(tmp_path / "bad.yaml")


def test_terrain_height_and_normal_on_a_slope_and_on_boxes():
    pitch = np.deg2rad(15.0)
    heights, normals = terrain_height_and_normal(SceneTerrain(ground_pitch=pitch), np.array([[2.0, 0.0], [-1.0, 3.0]]))
    np.testing.assert_allclose(heights, [2.0 * np.tan(pitch), -np.tan(pitch)])
    np.testing.assert_allclose(normals, [[-np.sin(pitch), 0.0, np.cos(pitch)]] * 2)
    terrain = SceneTerrain(boxes=stairs(0.05, 0.3, 3, start_x=1.0, width=2.0))
    points = np.array([[0.5, 0.0], [1.1, 0.0], [1.45, 0.9], [1.75, -0.5], [1.75, 1.1], [2.5, 0.0]])
    heights, normals = terrain_height_and_normal(terrain, points)
    np.testing.assert_allclose(heights, [0.0, 0.05, 0.10, 0.15, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(normals, np.tile([0.0, 0.0, 1.0], (6, 1)), atol=1e-12)
    # A box turned 90 degrees about z and one rolled by 0.2 rad: its top is inclined.
    turned = SceneTerrain(boxes=(TerrainBox("b", (2.0, 0.2, 0.4), (0.0, 0.0, 0.2), rpy=(0.0, 0.0, np.pi / 2)),))
    heights, _ = terrain_height_and_normal(turned, np.array([[0.0, 0.9], [0.9, 0.0]]))
    np.testing.assert_allclose(heights, [0.4, 0.0], atol=1e-12)
    rolled = SceneTerrain(boxes=(TerrainBox("r", (1.0, 1.0, 0.2), (0.0, 0.0, 0.0), rpy=(0.2, 0.0, 0.0)),))
    heights, normals = terrain_height_and_normal(rolled, np.array([[0.0, 0.0], [0.0, 0.3]]))
    np.testing.assert_allclose(heights, [0.1 / np.cos(0.2), 0.1 / np.cos(0.2) + 0.3 * np.tan(0.2)], atol=1e-12)
    np.testing.assert_allclose(normals[0], [0.0, -np.sin(0.2), np.cos(0.2)], atol=1e-12)


def test_a_robot_on_a_slope_has_not_fallen_and_a_real_fall_is_reported():
    pitch = np.deg2rad(15.0)  # walking down a 15 degree slope, 2 m below the start, trunk parallel to the ground
    terrain = SceneTerrain(ground_pitch=pitch)
    p_WB_xy = np.array([[-2.0, 0.0]])
    ground, normal = terrain_height_and_normal(terrain, p_WB_xy)
    along_slope = np.array([np.cos(-pitch / 2), 0.0, np.sin(-pitch / 2), 0.0])  # pitched nose-down by 15 degrees
    height_above = np.array([0.28])
    assert ground[0] < -0.5  # the trunk's world height is below the old 0.12 m threshold
    assert not has_fallen(along_slope[None], height_above, normal)[0]
    # A trunk on its side, or one lying on the slope, has fallen.
    on_its_side = np.array([[np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]])
    assert has_fallen(on_its_side, height_above, normal)[0]
    assert has_fallen(along_slope[None], np.array([0.1]), normal)[0]
    # On level ground, a 50 degree tilt is not a fall, 65 degrees is.
    level = np.array([[0.0, 0.0, 1.0]])
    for degrees, fallen in ((50.0, False), (65.0, True)):
        angle = np.deg2rad(degrees)
        rolled = np.array([[np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0]])
        assert has_fallen(rolled, height_above, level)[0] == fallen


def test_walking_down_a_slope_is_not_a_fall_and_a_collapse_on_it_is():
    """On a 15 degree slope the trunk ends 1 m below the start: only a fall test against the local ground passes."""
    from dataclasses import replace

    from broken_policies import LateCollapse

    from paloco_drake.evaluation import build_evaluation_diagram, run_scenario
    from paloco_drake.policies import load_policy

    scenario = replace(make_scenario("walk", duration=6.0), terrain=SceneTerrain(ground_pitch=np.deg2rad(-15.0)))
    log = run_scenario(build_evaluation_diagram(scenario, "paloco", log_period=0.02), scenario)
    assert log.p_WB[-1, 2] < -0.8  # well below the old fall threshold of a world height of 0.12 m
    assert not log.fell
    assert log.trunk_height_above_ground[log.time > 0.5].min() > 0.3
    collapsed = run_scenario(
        build_evaluation_diagram(scenario, LateCollapse(load_policy("paloco"), collapse_after_s=4.0), log_period=0.02),
        scenario,
    )
    assert collapsed.fell and 4.0 < collapsed.time[np.argmax(collapsed.fallen)] < 5.0
