"""The Go1 model loads in MuJoCo and Drake with the same joints, limits, masses, kinematics and mass matrix."""

import mujoco
import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from paloco_drake.models.go1 import constants
from paloco_drake.models.go1.agreement import (
    ModelPair,
    forward_kinematics_error,
    mass_matrix_error,
    total_masses,
)
from paloco_drake.models.go1.mujoco_spec import actuator_indices


@pytest.fixture(scope="module")
def pair() -> ModelPair:
    return ModelPair.load()


def test_joint_order_and_limits_agree(pair):
    mujoco_model, plant, model_instance = pair.mujoco_model, pair.plant, pair.model_instance
    hinge_names = [mujoco_model.joint(j).name for j in range(mujoco_model.njnt) if mujoco_model.jnt_type[j] == 3]
    assert tuple(hinge_names) == constants.JOINT_NAMES
    actuator_joints = [
        plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices(model_instance)
    ]
    assert tuple(actuator_joints) == constants.JOINT_NAMES
    np.testing.assert_array_equal(actuator_indices(mujoco_model), np.arange(constants.NUM_JOINTS))
    # Drake orders the joint coordinates as the constants do (the systems still map by name).
    starts = [plant.GetJointByName(name, model_instance).position_start() for name in constants.JOINT_NAMES]
    assert starts == sorted(starts)

    mujoco_ranges = mujoco_model.jnt_range[[mujoco_model.joint(name).id for name in constants.JOINT_NAMES]]
    drake_lower = [plant.GetJointByName(name).position_lower_limits()[0] for name in constants.JOINT_NAMES]
    drake_upper = [plant.GetJointByName(name).position_upper_limits()[0] for name in constants.JOINT_NAMES]
    np.testing.assert_array_equal(mujoco_ranges[:, 0], constants.JOINT_LOWER_LIMITS)
    np.testing.assert_array_equal(mujoco_ranges[:, 1], constants.JOINT_UPPER_LIMITS)
    np.testing.assert_array_equal(drake_lower, constants.JOINT_LOWER_LIMITS)
    np.testing.assert_array_equal(drake_upper, constants.JOINT_UPPER_LIMITS)

    mujoco_torque = mujoco_model.actuator_ctrlrange[actuator_indices(mujoco_model)]
    drake_torque = [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices(model_instance)]
    np.testing.assert_array_equal(mujoco_torque[:, 1], constants.TORQUE_LIMITS)
    np.testing.assert_array_equal(-mujoco_torque[:, 0], constants.TORQUE_LIMITS)
    np.testing.assert_array_equal(drake_torque, constants.TORQUE_LIMITS)


def test_total_mass_agrees(pair):
    mujoco_mass, drake_mass = total_masses(pair)
    assert abs(mujoco_mass - drake_mass) <= 1e-9 * drake_mass
    assert abs(drake_mass - 12.74) <= 0.01 * 12.74
    assert drake_mass == pytest.approx(constants.TOTAL_MASS, rel=1e-12)


def test_forward_kinematics_agree_at_random_configurations(pair):
    assert forward_kinematics_error(pair, num_samples=30, seed=7) <= 1e-6


def test_mass_matrix_agrees_at_random_configurations(pair):
    assert mass_matrix_error(pair, num_samples=30, seed=11) <= 1e-6


def test_the_comparisons_can_fail():
    """A perturbed MuJoCo model must show up in each comparison (guards against comparing a model with itself)."""
    shifted = ModelPair.load()
    shifted.mujoco_model.body_pos[shifted.mujoco_model.body(constants.CALF_BODY_NAMES[0]).id, 2] -= 0.001
    assert forward_kinematics_error(shifted, num_samples=3) > 5e-4
    assert mass_matrix_error(shifted, num_samples=3) > 1e-6
    heavier = ModelPair.load()
    heavier.mujoco_model.body_mass[heavier.mujoco_model.body(constants.CALF_BODY_NAMES[0]).id] += 0.1
    mujoco_mass, drake_mass = total_masses(heavier)
    assert mujoco_mass - drake_mass == pytest.approx(0.1)
    assert mass_matrix_error(heavier, num_samples=3) > 1e-3


def test_drake_parses_the_model_without_warnings(capfd):
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(constants.go1_mjcf_path()))
    plant.Finalize()
    captured = capfd.readouterr()
    assert "warning" not in (captured.out + captured.err).lower()


def test_collision_geometry_is_primitive_and_named(pair):
    mujoco_model = pair.mujoco_model
    geom_types = {int(mujoco_model.geom(name).type[0]) for name in constants.FOOT_GEOM_NAMES}
    assert geom_types == {int(mujoco.mjtGeom.mjGEOM_SPHERE)}
    assert mujoco_model.geom(constants.TRUNK_GEOM_NAME).type[0] == mujoco.mjtGeom.mjGEOM_BOX
    for name in (*constants.THIGH_GEOM_NAMES, *constants.CALF_GEOM_NAMES):
        assert mujoco_model.geom(name).type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE
    assert mujoco_model.geom(constants.FOOT_GEOM_NAMES[0]).size[0] == constants.FOOT_RADIUS
    assert np.all(mujoco_model.geom_condim == 3)
    assert mujoco_model.nmesh == 0
