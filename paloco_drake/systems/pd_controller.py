"""Joint-space PD with torque limits, the paper's 200 Hz PD."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, InputPort, LeafSystem, OutputPort
from pydrake.systems.primitives import Adder, MatrixGain, Saturation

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


class PrimitivePdController(Diagram):
    """The same PD law as PdController, built from Drake's C++ primitives (no Python call at each plant step).

    tau = sat(Kp q* + G x), with G = [-Kp S_q; -Kd S_v] selecting the Go1's joint angles and rates from its
    state x: Kp (q* - q) - Kd v, clipped to the torque limits. tests/test_systems.py holds it equal to
    ``paloco_drake.action.pd_torque`` (the one definition of the law); only the order of the sums differs.

    .. pydrake_system::
        name: PrimitivePdController
        input_ports:
        - q_desired        # rad, joint order of the Go1 constants
        - plant_state      # the Go1's [q, v]
        output_ports:
        - joint_torque     # N m, joint order
    """

    def __init__(
        self,
        indexing: Go1StateIndexing,
        kp: float = constants.KP,
        kd: float = constants.KD,
        torque_limits: np.ndarray = constants.TORQUE_LIMITS,
    ):
        super().__init__()
        builder = DiagramBuilder()
        n = constants.NUM_JOINTS
        state_gain = np.zeros((n, indexing.state_size))
        state_gain[np.arange(n), indexing.joint_positions] = -float(kp)
        state_gain[np.arange(n), indexing.joint_velocities] = -float(kd)
        target = builder.AddNamedSystem("kp_q_desired", MatrixGain(float(kp) * np.eye(n)))
        feedback = builder.AddNamedSystem("state_feedback", MatrixGain(state_gain))
        total = builder.AddNamedSystem("sum", Adder(2, n))
        limits = np.asarray(torque_limits, dtype=float)
        saturation = builder.AddNamedSystem("torque_limits", Saturation(-limits, limits))
        builder.Connect(target.get_output_port(), total.get_input_port(0))
        builder.Connect(feedback.get_output_port(), total.get_input_port(1))
        builder.Connect(total.get_output_port(), saturation.get_input_port())
        self._q_desired = builder.ExportInput(target.get_input_port(), "q_desired")
        self._plant_state = builder.ExportInput(feedback.get_input_port(), "plant_state")
        self._joint_torque = builder.ExportOutput(saturation.get_output_port(), "joint_torque")
        builder.BuildInto(self)

    def get_q_desired_input_port(self) -> InputPort:
        return self.get_input_port(self._q_desired)

    def get_plant_state_input_port(self) -> InputPort:
        return self.get_input_port(self._plant_state)

    def get_joint_torque_output_port(self) -> OutputPort:
        return self.get_output_port(self._joint_torque)


class PlantPdTarget(Diagram):
    """q* -> [q*, 0]: the desired state of the plant's PD-controlled actuators (``scene.plant_pd_gains``).

    With the PD inside the plant (``PlantConfig.joint_pd = "plant"``) this is all that stands between the
    policy's q* and the plant's desired-state input: the PD law itself runs in the plant's step. A C++
    primitive (MatrixGain), so it costs no Python call at each plant step.

    .. pydrake_system::
        name: PlantPdTarget
        input_ports:
        - q_desired        # rad, joint order of the Go1 constants (= the Go1's actuator order)
        output_ports:
        - desired_state    # [q* (12), v* = 0 (12)], the plant's desired_state input for the Go1
    """

    def __init__(self):
        super().__init__()
        builder = DiagramBuilder()
        n = constants.NUM_JOINTS
        gain = builder.AddNamedSystem(
            "q_desired_to_desired_state", MatrixGain(np.vstack([np.eye(n), np.zeros((n, n))]))
        )
        self._q_desired = builder.ExportInput(gain.get_input_port(), "q_desired")
        self._desired_state = builder.ExportOutput(gain.get_output_port(), "desired_state")
        builder.BuildInto(self)

    def get_q_desired_input_port(self) -> InputPort:
        return self.get_input_port(self._q_desired)

    def get_desired_state_output_port(self) -> OutputPort:
        return self.get_output_port(self._desired_state)
