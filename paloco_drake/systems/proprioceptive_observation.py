"""The 45-d proprioceptive observation o_t from the plant state, the command and the last action."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

from paloco_drake.go1_state import Go1StateIndexing
from paloco_drake.models.go1 import constants
from paloco_drake.observation import GRAVITY_DIRECTION_W, OBSERVATION_SCALES, OBSERVATION_SIZE, OBSERVATION_SLICES


def rotation_matrix_WB(quaternion_WB_wxyz: np.ndarray) -> np.ndarray:
    """R_WB (3, 3) of one unit quaternion q_WB [w, x, y, z], normalized first: bit for bit the matrix of
    ``paloco_drake.rotations.rotation_matrix_from_quaternion`` (tests/test_systems.py compares them), in Python
    floats, without that function's array-namespace dispatch (most of its cost for one quaternion).

    The norm sums the squares in order, as numpy's reduction over four entries does."""
    w, x, y, z = quaternion_WB_wxyz.tolist()
    norm = math.sqrt(((w * w + x * x) + y * y) + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


class ProprioceptiveObservation(LeafSystem):
    """o_t with the layout and scales of ``paloco_drake.observation`` (noise-free).

    The values are those of ``paloco_drake.observation.proprioceptive_observation`` bit for bit (the same float
    operations in the same order; tests/test_systems.py compares them), computed here without the array-namespace
    dispatch of the shared functions, which cost more than the arithmetic at one observation per policy step.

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
        self._slices = OBSERVATION_SLICES
        self._raw = np.empty(OBSERVATION_SIZE)
        """The unscaled o_t, written in place at each evaluation (its values never outlive the call)."""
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
        indexing = self._indexing
        x = self._plant_state.Eval(context)
        R_WB = rotation_matrix_WB(x[indexing.quaternion])
        # [w_WB_W; gravity_W] (2, 3) as rows, v^T R_WB as one batched product: the shapes of
        # paloco_drake.rotations.rotate_transposed, so the same numpy product computes the same values.
        vectors_W = np.stack([x[indexing.angular_velocity], GRAVITY_DIRECTION_W])
        vectors_B = (vectors_W[..., None, :] @ R_WB)[..., 0, :]
        raw = self._raw
        raw[self._slices["base_ang_vel"]] = vectors_B[0]
        raw[self._slices["projected_gravity"]] = vectors_B[1]
        raw[self._slices["command"]] = self._command.Eval(context)
        np.subtract(x[indexing.joint_positions], constants.DEFAULT_JOINT_ANGLES, out=raw[self._slices["joint_pos"]])
        raw[self._slices["joint_vel"]] = x[indexing.joint_velocities]
        raw[self._slices["last_action"]] = self._last_action.Eval(context)
        output.SetFromVector(raw * OBSERVATION_SCALES)
