"""A time-scheduled velocity command (vx, vy, wz)."""

from __future__ import annotations

import bisect
from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem, OutputPort


class VelocityCommandSource(LeafSystem):
    """Piecewise-constant command: entry (t_k, vx, vy, wz) holds from t_k until the next entry.

    Before the first entry's time the command is zero.

    .. pydrake_system::
        name: VelocityCommandSource
        output_ports:
        - command    # [vx m/s, vy m/s, wz rad/s], trunk heading frame
    """

    def __init__(self, schedule: Sequence[tuple[float, float, float, float]]):
        super().__init__()
        rows = np.asarray(schedule, dtype=float).reshape(-1, 4)
        if rows.size and np.any(np.diff(rows[:, 0]) < 0):
            raise ValueError("the command schedule's times must be non-decreasing")
        self._times = rows[:, 0]
        self._time_list = [float(t) for t in self._times]
        self._commands = rows[:, 1:]
        self._zero = np.zeros(3)
        self._command = self.DeclareVectorOutputPort("command", 3, self._calc_command)

    def get_command_output_port(self) -> OutputPort:
        return self._command

    def command_at(self, time: float) -> np.ndarray:
        """The command in force at `time` (s)."""
        k = bisect.bisect_right(self._time_list, time) - 1
        return np.zeros(3) if k < 0 else self._commands[k].copy()

    def _calc_command(self, context: Context, output: BasicVector) -> None:
        # bisect on a list: numpy's searchsorted costs more than the rest of this call for a few entries.
        k = bisect.bisect_right(self._time_list, context.get_time()) - 1
        output.SetFromVector(self._zero if k < 0 else self._commands[k])
