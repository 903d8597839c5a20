"""Joint damping in Drake: the same per-joint values as the MuJoCo env's for one setting, and its effect."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from paloco_drake.models.go1 import constants
from paloco_drake.scenarios import Scenario
from paloco_drake.scene import PlantConfig, SceneTerrain, add_go1_scene, set_joint_damping


def _scene():
    builder = DiagramBuilder()
    scene = add_go1_scene(builder, PlantConfig(), SceneTerrain())
    diagram = builder.Build()
    return scene, diagram


def test_drake_joint_damping_equals_the_mujoco_envs_for_the_same_setting():
    from training.env.config import load_env_config
    from training.env.go1_env import Go1MujocoEnv
    from training.evaluation.protocols import with_actuators, with_joint_losses

    config = with_joint_losses(with_actuators(load_env_config("smoke", {"num_envs": 1}), "nominal"), 2.0, None)
    mujoco_damping = Go1MujocoEnv(config).actuator_parameters.joint_damping[0]
    scene, diagram = _scene()
    context = scene.plant.CreateDefaultContext()
    set_joint_damping(scene.plant, context, scene.model_instance, 2.0)
    drake_damping = [
        scene.plant.GetJointByName(name, scene.model_instance).GetDampingVector(context)[0]
        for name in constants.JOINT_NAMES
    ]
    np.testing.assert_allclose(drake_damping, mujoco_damping)
    assert sorted(set(drake_damping)) == [1.0, 2.0]  # abduction at half


def _thigh_speed_after(damping: float) -> float:
    """|thigh rate| of a Go1 in free fall, unactuated, 0.05 s after the thigh was spun at 5 rad/s."""
    scene, diagram = _scene()
    context = diagram.CreateDefaultContext()
    plant_context = scene.plant.GetMyMutableContextFromRoot(context)
    x = scene.plant.GetPositionsAndVelocities(plant_context, scene.model_instance).copy()
    x[scene.indexing.position[2]] = 2.0  # high above the ground: no contact
    thigh = constants.JOINT_NAMES.index("FR_thigh_joint")
    x[scene.indexing.joint_velocities[thigh]] = 5.0
    scene.plant.SetPositionsAndVelocities(plant_context, scene.model_instance, x)
    scene.plant.get_actuation_input_port(scene.model_instance).FixValue(plant_context, np.zeros(12))
    set_joint_damping(scene.plant, plant_context, scene.model_instance, damping)
    Simulator(diagram, context).AdvanceTo(0.05)
    x = scene.plant.GetPositionsAndVelocities(plant_context, scene.model_instance)
    return abs(x[scene.indexing.joint_velocities[thigh]])


def test_a_damped_joint_slows_faster_in_drake_and_a_scenario_refuses_negative_damping():
    undamped, damped = _thigh_speed_after(0.0), _thigh_speed_after(2.5)
    assert damped < 0.8 * undamped
    with pytest.raises(ValueError, match="joint_damping"):
        Scenario("walk", "", 1.0, joint_damping=-1.0)
