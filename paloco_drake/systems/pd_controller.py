"""Joint-space PD with torque limits, the paper's 200 Hz PD."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

from paloco_drake.action import pd_torque
from paloco_drake.go1_state import Go1StateIndexing, decode_state
from paloco_drake.models.go1 import constants


class PdController(LeafSystem):
    """tau = clip(Kp (q* - q) - Kd v, -tau_max, tau_max).

    It has direct feedthrough and no state: the discrete plant samples it at every one of
    its steps (5 ms), which makes it the 200 Hz PD of the paper.

    .. pydrake_system::
        name: PdController
        input_ports:
        - q_desired        # rad, joint order of the Go1 constants
        - plant_state      # the plant's [q, v] (see paloco_drake.scene)
        output_ports:
        - joint_torque     # N m, joint order (= the Go1 plant's actuation order)
    """

    def __init__(
        self,
        indexing: Go1StateIndexing,
        kp: float = constants.KP,
        kd: float = constants.KD,
        torque_limits: np.ndarray = constants.TORQUE_LIMITS,
    ):
        super().__init__()
        self._indexing = indexing
        self._kp, self._kd = float(kp), float(kd)
        self._torque_limits = np.array(torque_limits, dtype=float)
        self._q_desired = self.DeclareVectorInputPort("q_desired", constants.NUM_JOINTS)
        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._joint_torque = self.DeclareVectorOutputPort("joint_torque", constants.NUM_JOINTS, self._calc_torque)

    def get_q_desired_input_port(self) -> InputPort:
        return self._q_desired

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_joint_torque_output_port(self) -> OutputPort:
        return self._joint_torque

    def _calc_torque(self, context: Context, output: BasicVector) -> None:
        state = decode_state(self._plant_state.Eval(context), self._indexing)
        torque = pd_torque(
            self._q_desired.Eval(context),
            state.joint_positions,
            state.joint_velocities,
            kp=self._kp,
            kd=self._kd,
            torque_limits=self._torque_limits,
        )
        output.SetFromVector(torque)
