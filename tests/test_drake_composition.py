"""Composing a scene: the Go1 and its terrain in a plant the caller owns, with other models in it."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.tree import BallRpyJoint, FixedOffsetFrame, SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from paloco_drake.evaluation import ScenarioRun, build_evaluation_diagram, run_scenario
from paloco_drake.examples import compose_with_extra_body
from paloco_drake.policies import load_policy
from paloco_drake.scenarios import ForceWindow, make_scenario
from paloco_drake.scene import PlantConfig, add_go1, add_go1_scene, add_plant, add_terrain, make_go1_scene
from paloco_drake.systems import ForceDisturbance

DURATION = 1.5


@pytest.fixture(scope="module")
def composed():
    return compose_with_extra_body.run(duration=DURATION)


@pytest.fixture(scope="module")
def alone():
    scenario = make_scenario("stand", duration=DURATION)
    return run_scenario(build_evaluation_diagram(scenario, load_policy("default_pose")), scenario)


def test_the_example_composes_an_extra_body_before_the_go1(composed, capsys):
    assert composed.plant_state_size == 37 + 13  # the ball's quaternion floating joint: 7 + 6
    assert composed.go1_state_size == 37
    # The ball fell 0.9 m and rests on the ground where it was dropped.
    np.testing.assert_allclose(composed.ball_position_W, [0.6, 0.5, compose_with_extra_body.BALL_RADIUS], atol=2e-3)
    assert not composed.go1_log.fell
    assert compose_with_extra_body.main(["--duration", "0.2"]) == 0
    printed = capsys.readouterr().out
    assert "plant state: 50 entries; the Go1's own state port: 37" in printed


def run_with_a_jointed_body_first(duration: float):
    """A ball-jointed weight hanging 5 m to the Go1's left, added before the Go1: the plant puts it first in q and v."""
    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, PlantConfig())
    instance = plant.AddModelInstance("weight")
    weight = plant.AddRigidBody("weight", instance, SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    pivot = plant.AddFrame(FixedOffsetFrame("pivot", plant.world_frame(), RigidTransform([0.0, 5.0, 2.0])))
    joint = plant.AddJoint(BallRpyJoint("pivot_joint", pivot, weight.body_frame()))
    go1 = add_go1(plant, scene_graph)
    terrain = add_terrain(plant)
    plant.Finalize()
    assert joint.position_start() == 0 and plant.GetBodyByName("trunk").floating_positions_start() == 3
    scene = make_go1_scene(plant, scene_graph, go1, terrain)
    scenario = make_scenario("stand", duration=duration)
    return run_scenario(
        build_evaluation_diagram(scenario, load_policy("default_pose"), builder=builder, scene=scene), scenario
    )


@pytest.mark.parametrize("composition", ["free_ball", "jointed_body_first"])
def test_other_models_in_the_plant_do_not_shift_the_go1s_state(composition, composed, alone):
    """With a jointed body first in the plant's state, whole-plant indices would read the wrong entries."""
    log = composed.go1_log if composition == "free_ball" else run_with_a_jointed_body_first(DURATION)
    np.testing.assert_allclose(log.time, alone.time)
    np.testing.assert_allclose(log.p_WB, alone.p_WB, atol=1e-6)
    np.testing.assert_allclose(log.joint_positions, alone.joint_positions, atol=1e-6)
    np.testing.assert_allclose(log.joint_torques, alone.joint_torques, atol=1e-4)


def test_a_simulator_advanced_in_steps_matches_one_run(alone):
    scenario = make_scenario("stand", duration=DURATION)
    simulation = ScenarioRun(build_evaluation_diagram(scenario, load_policy("default_pose")), scenario)
    for time in (0.3, 0.71, DURATION):
        simulation.advance_to(time)
        assert simulation.time == pytest.approx(time)
    np.testing.assert_array_equal(simulation.log().p_WB, alone.p_WB)


def test_the_scene_handles_name_the_ground_and_trunk_geometries():
    scene = add_go1_scene(DiagramBuilder())
    inspector = scene.scene_graph.model_inspector()
    assert inspector.GetName(scene.ground_geometry_id) == "ground"
    (trunk_geometry,) = scene.trunk_geometry_ids
    assert inspector.GetName(trunk_geometry).endswith("trunk_collision")
    assert inspector.GetFrameId(trunk_geometry) == scene.plant.GetBodyFrameIdOrThrow(scene.trunk.index())
    assert len(scene.go1.thigh_geometry_ids) == len(scene.go1.calf_geometry_ids) == 4


def test_models_go_in_before_finalize_and_handles_come_after():
    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, PlantConfig())
    go1 = add_go1(plant, scene_graph)
    terrain = add_terrain(plant)
    with pytest.raises(RuntimeError, match="Finalize"):
        make_go1_scene(plant, scene_graph, go1, terrain)
    plant.Finalize()
    with pytest.raises(RuntimeError, match="before plant.Finalize"):
        add_go1(plant, scene_graph)
    assert make_go1_scene(plant, scene_graph, go1, terrain).indexing.state_size == 37


def test_two_systems_of_one_kind_share_a_diagram():
    """Systems take their names from the builder, so two disturbances (or two of anything) can coexist."""
    builder = DiagramBuilder()
    scene = add_go1_scene(builder)
    window = ForceWindow(0.0, 1.0, (1.0, 0.0, 0.0))
    for name in ("push_a", "push_b"):
        disturbance = builder.AddNamedSystem(
            name, ForceDisturbance(scene.trunk.index(), scene.p_BoBcm_B, scene.indexing, windows=(window,))
        )
        builder.Connect(scene.get_go1_state_output_port(), disturbance.get_plant_state_input_port())
    diagram = builder.Build()
    assert {"push_a", "push_b"} <= {system.get_name() for system in diagram.GetSystems()}
