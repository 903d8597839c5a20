"""The Drake scene builder: terrain, friction and collision filtering."""

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.systems.framework import DiagramBuilder

from paloco_drake.models.go1 import constants
from paloco_drake.scene import (
    ContactParameters,
    PlantConfig,
    SceneTerrain,
    add_go1_scene,
    drake_friction_for_effective,
    stairs,
)


def combined(a: float, b: float) -> float:
    return 2 * a * b / (a + b)


def test_friction_is_solved_so_that_drake_combines_to_the_effective_value():
    for robot in (0.5, 1.0, 1.5):
        for effective in (0.25, 0.8, 0.99 * 2 * robot):
            assert combined(robot, drake_friction_for_effective(effective, robot)) == pytest.approx(effective)
    with pytest.raises(ValueError, match="cannot be reached"):
        drake_friction_for_effective(2.5, 1.0)


def test_terrain_boxes_incline_and_friction_are_registered():
    terrain = SceneTerrain(ground_friction=0.4, ground_pitch=0.1, boxes=stairs(0.05, 0.3, 3, friction=0.7))
    scene = add_go1_scene(DiagramBuilder(), PlantConfig(contact=ContactParameters(robot_friction=1.0)), terrain)
    inspector = scene.scene_graph.model_inspector()
    world_frame = scene.plant.GetBodyFrameIdOrThrow(scene.plant.world_body().index())
    world_geometries = {inspector.GetName(g): g for g in inspector.GetGeometries(world_frame, Role.kProximity)}
    assert {"ground", "stair_0", "stair_1", "stair_2"} <= set(world_geometries)
    ground_friction = inspector.GetProximityProperties(world_geometries["ground"]).GetProperty(
        "material", "coulomb_friction"
    )
    assert combined(1.0, ground_friction.static_friction()) == pytest.approx(0.4)
    stair = inspector.GetProximityProperties(world_geometries["stair_2"])
    assert combined(1.0, stair.GetProperty("material", "coulomb_friction").static_friction()) == pytest.approx(0.7)
    assert stair.GetProperty("material", "relaxation_time") == ContactParameters().relaxation_time
    # The top of stair k is at (k + 1) * step height.
    X_WS = inspector.GetPoseInFrame(world_geometries["stair_2"])
    assert X_WS.translation()[2] * 2 == pytest.approx(0.15)


def test_every_robot_geometry_has_explicit_contact_properties_and_no_self_collision():
    scene = add_go1_scene(DiagramBuilder())
    inspector = scene.scene_graph.model_inspector()
    assert len(scene.robot_geometry_ids) == len(constants.ROBOT_GEOM_NAMES)
    for geometry_id in scene.robot_geometry_ids:
        properties = inspector.GetProximityProperties(geometry_id)
        assert properties.GetProperty("material", "point_contact_stiffness") == 2.0e5
        assert properties.GetProperty("material", "relaxation_time") == 0.02
    robot = set(scene.robot_geometry_ids)
    for geometry_a, geometry_b in inspector.GetCollisionCandidates():
        assert not (geometry_a in robot and geometry_b in robot)
    candidates = inspector.GetCollisionCandidates()
    assert len(candidates) == len(robot)  # each robot geometry against the ground, nothing else
    assert np.array_equal(scene.indexing.joint_positions, np.arange(7, 19))
