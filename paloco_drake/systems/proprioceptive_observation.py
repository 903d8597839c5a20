"""The 45-d proprioceptive observation o_t from the plant state, the command and the last action."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

from paloco_drake.go1_state import Go1StateIndexing, decode_state
from paloco_drake.models.go1 import constants
from paloco_drake.observation import GRAVITY_DIRECTION_W, OBSERVATION_SIZE, proprioceptive_observation
from paloco_drake.rotations import express_in_body


class ProprioceptiveObservation(LeafSystem):
    """o_t with the layout and scales of ``paloco_drake.observation`` (noise-free).

    .. pydrake_system::
        name: ProprioceptiveObservation
        input_ports:
        - plant_state    # the plant's [q, v]
        - command        # [vx m/s, vy m/s, wz rad/s]
        - last_action    # the policy's previous action (policy units)
        output_ports:
        - observation    # o_t (45), scaled
    """

    def __init__(self, indexing: Go1StateIndexing):
        super().__init__()
        self._indexing = indexing
        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._command = self.DeclareVectorInputPort("command", 3)
        self._last_action = self.DeclareVectorInputPort("last_action", constants.NUM_JOINTS)
        self._observation = self.DeclareVectorOutputPort("observation", OBSERVATION_SIZE, self._calc_observation)

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_command_input_port(self) -> InputPort:
        return self._command

    def get_last_action_input_port(self) -> InputPort:
        return self._last_action

    def get_observation_output_port(self) -> OutputPort:
        return self._observation

    def _calc_observation(self, context: Context, output: BasicVector) -> None:
        state = decode_state(self._plant_state.Eval(context), self._indexing)
        # One rotation matrix for both body-frame quantities (computing it is most of this system's cost).
        w_WB_B, gravity_B = express_in_body(state.quaternion_WB, np.stack([state.w_WB_W, GRAVITY_DIRECTION_W]))
        observation = proprioceptive_observation(
            w_WB_B=w_WB_B,
            quaternion_WB_wxyz=state.quaternion_WB,
            projected_gravity_B=gravity_B,
            command=self._command.Eval(context),
            joint_positions=state.joint_positions,
            joint_velocities=state.joint_velocities,
            last_action=self._last_action.Eval(context),
        )
        output.SetFromVector(np.asarray(observation))
