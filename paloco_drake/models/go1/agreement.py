"""How closely MuJoCo and Drake agree on the Go1 model: mass, forward kinematics, mass matrix.

``python -m paloco_drake.models.go1.agreement`` prints the figures; the tests assert them.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import mujoco
import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from paloco_drake.go1_state import Go1State, mujoco_qpos_qvel
from paloco_drake.models.go1 import constants
from paloco_drake.models.go1.mujoco_spec import joint_dof_indices, joint_qpos_indices
from paloco_drake.rotations import rotation_matrix_from_quaternion

BODY_NAMES = (
    constants.TRUNK_BODY_NAME,
    *constants.HIP_BODY_NAMES,
    *constants.THIGH_BODY_NAMES,
    *constants.CALF_BODY_NAMES,
)


@dataclass
class ModelPair:
    """The project's go1.xml loaded in both simulators."""

    mujoco_model: mujoco.MjModel
    mujoco_data: mujoco.MjData
    plant: MultibodyPlant
    model_instance: object

    @staticmethod
    def load() -> ModelPair:
        mujoco_model = mujoco.MjModel.from_xml_path(str(constants.go1_mjcf_path()))
        plant = MultibodyPlant(0.0)
        (model_instance,) = Parser(plant).AddModels(str(constants.go1_mjcf_path()))
        plant.Finalize()
        return ModelPair(mujoco_model, mujoco.MjData(mujoco_model), plant, model_instance)

    def set_state(self, state: Go1State, drake_context) -> None:
        model, data = self.mujoco_model, self.mujoco_data
        data.qpos[:], data.qvel[:] = mujoco_qpos_qvel(
            state, model.nq, model.nv, joint_qpos_indices(model), joint_dof_indices(model)
        )
        mujoco.mj_forward(model, data)
        trunk = self.plant.GetBodyByName(constants.TRUNK_BODY_NAME, self.model_instance)
        self.plant.SetFreeBodyPose(drake_context, trunk, RigidTransform(Quaternion(state.quaternion_WB), state.p_WB))
        for name, angle in zip(constants.JOINT_NAMES, state.joint_positions):
            self.plant.GetJointByName(name, self.model_instance).set_angle(drake_context, float(angle))


def random_configuration(rng: np.random.Generator) -> Go1State:
    """A random trunk pose and random joint angles within the joint ranges, at rest."""
    quaternion = rng.normal(size=4)
    return Go1State(
        quaternion_WB=quaternion / np.linalg.norm(quaternion),
        p_WB=rng.uniform(-1.0, 1.0, size=3),
        w_WB_W=np.zeros(3),
        v_WB_W=np.zeros(3),
        joint_positions=rng.uniform(constants.JOINT_LOWER_LIMITS, constants.JOINT_UPPER_LIMITS),
        joint_velocities=np.zeros(constants.NUM_JOINTS),
    )


def total_masses(pair: ModelPair) -> tuple[float, float]:
    """(MuJoCo, Drake) total mass in kg."""
    return float(pair.mujoco_model.body_mass.sum()), float(pair.plant.CalcTotalMass(pair.plant.CreateDefaultContext()))


def forward_kinematics_error(pair: ModelPair, num_samples: int = 100, seed: int = 0) -> float:
    """Largest distance (m, max-norm) between body origins and foot centres over random configurations."""
    context = pair.plant.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(num_samples):
        pair.set_state(random_configuration(rng), context)
        for name in BODY_NAMES:
            X_WB = pair.plant.GetBodyByName(name, pair.model_instance).EvalPoseInWorld(context)
            p_WB_mujoco = pair.mujoco_data.xpos[pair.mujoco_model.body(name).id]
            worst = max(worst, float(np.abs(X_WB.translation() - p_WB_mujoco).max()))
        for calf, foot in zip(constants.CALF_BODY_NAMES, constants.FOOT_GEOM_NAMES):
            X_WC = pair.plant.GetBodyByName(calf, pair.model_instance).EvalPoseInWorld(context)
            p_WFoot_mujoco = pair.mujoco_data.geom_xpos[pair.mujoco_model.geom(foot).id]
            worst = max(worst, float(np.abs(X_WC.multiply(constants.p_CalfFoot_Calf) - p_WFoot_mujoco).max()))
    return worst


def mass_matrix_error(pair: ModelPair, num_samples: int = 100, seed: int = 0) -> float:
    """Largest |M_Drake - T^T M_MuJoCo T| relative to max |M_Drake| over random configurations.

    T maps Drake's generalized velocities [w_WB_W, v_WB_W, joint rates] to MuJoCo's
    [v_WB_W, w_WB_B, joint rates]; both matrices include the joints' armature.
    """
    model, data, plant = pair.mujoco_model, pair.mujoco_data, pair.plant
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    trunk = plant.GetBodyByName(constants.TRUNK_BODY_NAME, pair.model_instance)
    w_start = trunk.floating_velocities_start_in_v()
    drake_joint_dofs = [plant.GetJointByName(n, pair.model_instance).velocity_start() for n in constants.JOINT_NAMES]
    dof_indices = joint_dof_indices(model)
    worst = 0.0
    for _ in range(num_samples):
        state = random_configuration(rng)
        pair.set_state(state, context)
        M_mujoco = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M_mujoco)
        M_drake = plant.CalcMassMatrix(context)
        T = np.zeros((model.nv, plant.num_velocities()))
        T[0:3, w_start + 3 : w_start + 6] = np.eye(3)
        T[3:6, w_start : w_start + 3] = rotation_matrix_from_quaternion(state.quaternion_WB).T
        T[dof_indices, drake_joint_dofs] = 1.0
        worst = max(worst, float(np.abs(T.T @ M_mujoco @ T - M_drake).max() / np.abs(M_drake).max()))
    return worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="MuJoCo / Drake agreement on the Go1 model.")
    parser.add_argument("--samples", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    arguments = parser.parse_args(argv)
    pair = ModelPair.load()
    mujoco_mass, drake_mass = total_masses(pair)
    print(
        f"total mass: MuJoCo {mujoco_mass:.9f} kg, Drake {drake_mass:.9f} kg, "
        f"relative difference {abs(mujoco_mass - drake_mass) / drake_mass:.2e}"
    )
    print(
        f"forward kinematics, {arguments.samples} random configurations: "
        f"largest difference {forward_kinematics_error(pair, arguments.samples, arguments.seed):.2e} m"
    )
    print(
        f"mass matrix, {arguments.samples} random configurations: "
        f"largest relative difference {mass_matrix_error(pair, arguments.samples, arguments.seed):.2e}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
