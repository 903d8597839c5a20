"""External forces on the trunk: impulses and constant forces over the scenario's force windows."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

from paloco_drake.force_window import ForceWindow
from paloco_drake.go1_state import Go1StateIndexing, decode_state
from paloco_drake.rotations import express_in_body, express_in_world, yaw_from_quaternion


class ForceDisturbance(LeafSystem):
    """Applies the sum of its force windows at the trunk's centre of mass.

    The windows are fixed at construction (a scenario's random pushes are drawn up front,
    ``Scenario.all_force_windows``), so the system has no hidden state and the same
    Context gives the same force.

    The force depends on time only (and the trunk orientation for body-frame entries), so
    a discrete plant samples it at each of its steps, as MuJoCo's ``xfrc_applied`` is.

    .. pydrake_system::
        name: ForceDisturbance
        input_ports:
        - plant_state          # the plant's [q, v], for the trunk orientation
        output_ports:
        - spatial_forces       # List[ExternallyAppliedSpatialForce], on the trunk at its COM
        - force_W              # N, the applied force expressed in the world frame
        - force_B              # N, the same force expressed in the trunk frame (what F_t records)
    """

    def __init__(
        self,
        trunk_body_index: BodyIndex,
        p_BoBcm_B: np.ndarray,
        indexing: Go1StateIndexing,
        windows: tuple[ForceWindow, ...] = (),
    ):
        super().__init__()
        self._trunk_body_index = trunk_body_index
        self._p_BoBcm_B = np.asarray(p_BoBcm_B, dtype=float)
        self._indexing = indexing
        self._windows = tuple(windows)

        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._spatial_forces = self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[float]()]),
            self._calc_spatial_forces,
        )
        self._force_W = self.DeclareVectorOutputPort("force_W", 3, self._calc_force_W)
        self._force_B = self.DeclareVectorOutputPort("force_B", 3, self._calc_force_B)

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_spatial_forces_output_port(self) -> OutputPort:
        return self._spatial_forces

    def get_force_W_output_port(self) -> OutputPort:
        return self._force_W

    def get_force_B_output_port(self) -> OutputPort:
        return self._force_B

    def force_W_at(self, time: float, quaternion_WB: np.ndarray) -> np.ndarray:
        """The total force (N, world frame) at `time` for a trunk at orientation q_WB."""
        force_W = np.zeros(3)
        for window in self._windows:
            if window.active(time):
                force = np.asarray(window.force, dtype=float)
                if window.frame == "body":
                    force = express_in_world(quaternion_WB, force)
                elif window.frame == "heading":
                    yaw = float(yaw_from_quaternion(quaternion_WB))
                    c, s = np.cos(yaw), np.sin(yaw)
                    force = np.array([c * force[0] - s * force[1], s * force[0] + c * force[1], force[2]])
                force_W += force
        return force_W

    def _quaternion_WB(self, context: Context) -> np.ndarray:
        return decode_state(self._plant_state.Eval(context), self._indexing).quaternion_WB

    def _context_force_W(self, context: Context) -> np.ndarray:
        time = context.get_time()
        # The plant samples this at each of its steps: skip reading the state when no window is on (most steps).
        if not any(window.active(time) for window in self._windows):
            return np.zeros(3)
        return self.force_W_at(time, self._quaternion_WB(context))

    def _calc_force_W(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._context_force_W(context))

    def _calc_force_B(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(express_in_body(self._quaternion_WB(context), self._context_force_W(context)))

    def _calc_spatial_forces(self, context: Context, output: Value) -> None:
        applied = ExternallyAppliedSpatialForce_[float]()
        applied.body_index = self._trunk_body_index
        applied.p_BoBq_B = self._p_BoBcm_B
        applied.F_Bq_W = SpatialForce(np.zeros(3), self._context_force_W(context))
        output.set_value([applied])
