"""The teachers' privileged observations from the Drake plant: F_t, T_t and S_t with the layouts of
``paloco_drake.privileged`` (noise-free, as an evaluation in the training env with noise level 0)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import GeometryId
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, InputPort, LeafSystem, OutputPort

from paloco_drake import privileged
from paloco_drake.go1_state import Go1StateIndexing, decode_state
from paloco_drake.models.go1 import constants
from paloco_drake.rotations import express_in_body, rotation_matrix_from_quaternion, yaw_from_quaternion
from paloco_drake.terrain import SceneTerrain, terrain_height_and_normal


class ForceHistory(LeafSystem):
    """F_t: the external force on the trunk over the last 10 policy steps, trunk frame, oldest first, scaled.

    As in training, each policy step records the force applied during the step that just ended, expressed in
    the trunk frame of the state it ended in. The policy events fire half a plant step before each policy
    instant t (paloco_drake.evaluation), where the state is already x(t) and the disturbance's force is the one
    of the plant step that ends at t. The output is the stored history with that newest entry pushed on (so
    a policy event at the same instant sees it); the periodic event stores it.

    .. pydrake_system::
        name: ForceHistory
        input_ports:
        - force_W        # N, the disturbance's applied force, world frame
        - plant_state    # the Go1's [q, v]
        output_ports:
        - force_observation    # F_t (30)
    """

    def __init__(self, indexing: Go1StateIndexing, period: float = constants.POLICY_TIME_STEP, offset: float = 0.0):
        super().__init__()
        self._indexing = indexing
        self._force_W = self.DeclareVectorInputPort("force_W", 3)
        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._history_state = self.DeclareDiscreteState(privileged.FORCE_HISTORY_LENGTH * 3)
        self._output = self.DeclareVectorOutputPort(
            "force_observation", privileged.FORCE_OBSERVATION_SIZE, self._calc_observation
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=offset, update=self._update)

    def get_force_W_input_port(self) -> InputPort:
        return self._force_W

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_force_observation_output_port(self) -> OutputPort:
        return self._output

    def _current_history_B(self, context: Context) -> np.ndarray:
        quaternion = decode_state(self._plant_state.Eval(context), self._indexing).quaternion_WB
        newest_B = express_in_body(quaternion, self._force_W.Eval(context))
        stored = context.get_discrete_state(self._history_state).get_value().reshape(-1, 3)
        return np.vstack([stored[1:], newest_B])

    def _calc_observation(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(privileged.force_observation(self._current_history_B(context)))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        discrete_state.get_mutable_vector(self._history_state).SetFromVector(
            self._current_history_B(context).reshape(-1)
        )


class TerrainScan(LeafSystem):
    """T_t: the terrain heights at the 187 samples around the trunk (heading frame), from the scene's terrain.

    .. pydrake_system::
        name: TerrainScan
        input_ports:
        - plant_state    # the Go1's [q, v]
        output_ports:
        - terrain_observation    # T_t (187)
    """

    def __init__(self, indexing: Go1StateIndexing, terrain: SceneTerrain):
        super().__init__()
        self._indexing, self._terrain = indexing, terrain
        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._output = self.DeclareVectorOutputPort(
            "terrain_observation", privileged.TERRAIN_OBSERVATION_SIZE, self._calc_observation
        )

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_terrain_observation_output_port(self) -> OutputPort:
        return self._output

    def heights(self, p_WB: np.ndarray, quaternion_WB: np.ndarray) -> np.ndarray:
        """m; the terrain heights at the samples of a trunk at p_WB with orientation q_WB."""
        points = privileged.terrain_sample_points_W(p_WB[:2], yaw_from_quaternion(quaternion_WB))
        return terrain_height_and_normal(self._terrain, points)[0]

    def _calc_observation(self, context: Context, output: BasicVector) -> None:
        state = decode_state(self._plant_state.Eval(context), self._indexing)
        heights = self.heights(state.p_WB, state.quaternion_WB)
        output.SetFromVector(privileged.terrain_observation(state.p_WB[2], heights))


def _leg_of_geometry(per_leg: Sequence[GeometryId | Sequence[GeometryId]]) -> dict[GeometryId, int]:
    """{geometry: leg index} from one geometry or several per leg, leg order."""
    legs = {}
    for leg, geometries in enumerate(per_leg):
        for geometry_id in (geometries,) if isinstance(geometries, GeometryId) else geometries:
            legs[geometry_id] = leg
    return legs


class PrivilegedState(LeafSystem):
    """S_t: trunk velocity, the model's added mass and COM offset, friction, foot forces and thigh/calf contacts;
    with `actuator_observation` given, A_t follows S_t (for teachers whose ``state_size`` is 40).

    The Drake Go1 is the nominal model (no added mass, no COM offset); friction is the terrain's effective
    robot-ground coefficient. Foot forces are the contact forces on each foot sphere (trunk frame), thigh and
    calf flags whether that geometry touches anything, from the plant's contact results. A_t is a constant of
    the system (paloco_drake.privileged.actuator_observation of the joints the scenario sets).

    .. pydrake_system::
        name: PrivilegedState
        input_ports:
        - plant_state        # the Go1's [q, v]
        - contact_results    # the plant's ContactResults
        output_ports:
        - state_observation  # S_t (28), or S_t and A_t (40)
    """

    def __init__(
        self,
        indexing: Go1StateIndexing,
        foot_geometry_ids: tuple[GeometryId, ...],
        thigh_geometry_ids: Sequence[GeometryId | Sequence[GeometryId]],
        calf_geometry_ids: Sequence[GeometryId | Sequence[GeometryId]],
        friction: float,
        added_mass: float = 0.0,
        com_displacement_B: np.ndarray | None = None,
        actuator_observation: np.ndarray | None = None,
    ):
        super().__init__()
        self._indexing = indexing
        self._foot = {geometry_id: k for k, geometry_id in enumerate(foot_geometry_ids)}
        self._thigh = _leg_of_geometry(thigh_geometry_ids)
        self._calf = _leg_of_geometry(calf_geometry_ids)
        self._friction, self._added_mass = float(friction), float(added_mass)
        self._com_displacement_B = np.zeros(3) if com_displacement_B is None else np.asarray(com_displacement_B, float)
        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._contact_results = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self._actuators = (
            np.zeros(0) if actuator_observation is None else np.asarray(actuator_observation, dtype=float).ravel()
        )
        expected = privileged.ACTUATOR_OBSERVATION_SIZE
        if self._actuators.size not in (0, expected):
            raise ValueError(f"actuator_observation must have {expected} values, got {self._actuators.size}")
        self._output = self.DeclareVectorOutputPort(
            "state_observation", privileged.STATE_OBSERVATION_SIZE + self._actuators.size, self._calc_observation
        )

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_contact_results_input_port(self) -> InputPort:
        return self._contact_results

    def get_state_observation_output_port(self) -> OutputPort:
        return self._output

    def contacts(self, context: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(foot forces on the feet, world frame (4, 3) N; thigh contact (4,); calf contact (4,))."""
        results: ContactResults = self._contact_results.Eval(context)
        foot_force_W = np.zeros((constants.NUM_LEGS, 3))
        thigh, calf = np.zeros(constants.NUM_LEGS), np.zeros(constants.NUM_LEGS)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            # contact_force() acts on the body of geometry B; geometry A feels its negative.
            for geometry_id, sign in ((pair.id_A, -1.0), (pair.id_B, 1.0)):
                if geometry_id in self._foot:
                    foot_force_W[self._foot[geometry_id]] += sign * info.contact_force()
                elif geometry_id in self._thigh:
                    thigh[self._thigh[geometry_id]] = 1.0
                elif geometry_id in self._calf:
                    calf[self._calf[geometry_id]] = 1.0
        return foot_force_W, thigh, calf

    def _calc_observation(self, context: Context, output: BasicVector) -> None:
        state = decode_state(self._plant_state.Eval(context), self._indexing)
        foot_force_W, thigh, calf = self.contacts(context)
        R_WB = rotation_matrix_from_quaternion(state.quaternion_WB)
        output.SetFromVector(
            np.concatenate(
                [
                    privileged.state_observation(
                        v_WB_B=R_WB.T @ state.v_WB_W,
                        added_mass=self._added_mass,
                        friction=self._friction,
                        com_displacement_B=self._com_displacement_B,
                        foot_forces_B=foot_force_W @ R_WB,
                        thigh_contact=thigh,
                        calf_contact=calf,
                    ),
                    self._actuators,
                ]
            )
        )
