"""A heading-holding yaw-rate command: legged_gym's heading command, as an operator's joystick would steer."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

from paloco_drake.go1_state import Go1StateIndexing, decode_state
from paloco_drake.heading import HEADING_HOLD_GAIN, MAX_YAW_RATE_COMMAND, heading_hold_yaw_rate
from paloco_drake.rotations import yaw_from_quaternion

__all__ = ["HEADING_HOLD_GAIN", "MAX_YAW_RATE_COMMAND", "HeadingHold", "heading_hold_yaw_rate"]


class HeadingHold(LeafSystem):
    """Passes vx and vy of a velocity command through and replaces its wz by a yaw rate that steers the trunk's
    heading (its yaw in the world frame) back to `target_heading`.

    A velocity-tracking policy walks a heading, not a path: a small yaw-rate bias, or a step that turns it, is
    never undone under an open-loop command. The heading command of legged_gym closes that loop; a scenario
    that asks for it (``Scenario.heading_hold_gain``) measures what the policy does on a line, as an operator
    would steer it. The input's wz is ignored (the scenario refuses a non-zero one).

    .. pydrake_system::
        name: HeadingHold
        input_ports:
        - command        # [vx m/s, vy m/s, wz rad/s], trunk heading frame
        - plant_state    # the Go1's [q, v]
        output_ports:
        - command        # [vx m/s, vy m/s, wz rad/s]: wz = clip(gain wrap(target - yaw), +-max_yaw_rate)
    """

    def __init__(
        self,
        indexing: Go1StateIndexing,
        target_heading: float = 0.0,
        gain: float = HEADING_HOLD_GAIN,
        max_yaw_rate: float = MAX_YAW_RATE_COMMAND,
    ):
        super().__init__()
        if not (math.isfinite(gain) and gain > 0.0):
            raise ValueError(f"the heading hold's gain must be positive and finite, got {gain}")
        if not (math.isfinite(max_yaw_rate) and max_yaw_rate > 0.0):
            raise ValueError(f"the heading hold's max_yaw_rate must be positive and finite, got {max_yaw_rate}")
        if not math.isfinite(target_heading):
            raise ValueError(f"the heading hold's target_heading must be finite, got {target_heading}")
        self._indexing = indexing
        self._target_heading = float(target_heading)
        self._gain = float(gain)
        self._max_yaw_rate = float(max_yaw_rate)
        self._command_in = self.DeclareVectorInputPort("command", 3)
        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._command_out = self.DeclareVectorOutputPort("command", 3, self._calc_command)

    def get_command_input_port(self) -> InputPort:
        return self._command_in

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_command_output_port(self) -> OutputPort:
        return self._command_out

    def _calc_command(self, context: Context, output: BasicVector) -> None:
        command = np.array(self._command_in.Eval(context), dtype=float)
        state = decode_state(self._plant_state.Eval(context), self._indexing)
        yaw = float(yaw_from_quaternion(state.quaternion_WB))
        command[2] = heading_hold_yaw_rate(self._target_heading, yaw, self._gain, self._max_yaw_rate)
        output.SetFromVector(command)
