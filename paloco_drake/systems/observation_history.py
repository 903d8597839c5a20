"""The last 50 observations H_t, kept in discrete state and updated at the policy rate."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, Context, DiscreteValues, InputPort, LeafSystem, OutputPort

from paloco_drake.models.go1 import constants
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE


class ObservationHistory(LeafSystem):
    """H_t: the last `length` observations, oldest first, flattened row-major (length x 45).

    The discrete state holds H_{t-1} (and a flag saying whether it holds anything yet).
    The output is H_t = push(H_{t-1}, o_t) with the current input o_t, so that a policy
    whose update event fires at the same instant as this system's sees the observation
    of that instant; the same value is then stored by the periodic update. Before the
    first update the history is the current observation repeated (``initial_history``),
    as in training. Updates fire at t = offset + k * period and once at initialization.

    .. pydrake_system::
        name: ObservationHistory
        input_ports:
        - observation    # o_t (45)
        output_ports:
        - history        # H_t (length x 45, flattened), oldest first
    """

    def __init__(
        self,
        period: float = constants.POLICY_TIME_STEP,
        offset: float = 0.0,
        length: int = HISTORY_LENGTH,
        observation_size: int = OBSERVATION_SIZE,
    ):
        super().__init__()
        self._length, self._observation_size = length, observation_size
        self._observation = self.DeclareVectorInputPort("observation", observation_size)
        # Group 0: the stored history; group 1: 1.0 once something has been stored.
        self._history_state = self.DeclareDiscreteState(length * observation_size)
        self._filled_state = self.DeclareDiscreteState(1)
        self._history = self.DeclareVectorOutputPort("history", length * observation_size, self._calc_history)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=offset, update=self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)

    def get_observation_input_port(self) -> InputPort:
        return self._observation

    def get_history_output_port(self) -> OutputPort:
        return self._history

    def _calc_history(self, context: Context, output: BasicVector) -> None:
        # H_t written straight into the output: the copies push_history / initial_history make (the same values),
        # without their intermediate arrays (H_t is 2250 numbers, evaluated once per policy step).
        observation = self._observation.Eval(context)
        history = output.get_mutable_value()
        size = self._observation_size
        if context.get_discrete_state(self._filled_state).GetAtIndex(0) == 0.0:
            history.reshape(self._length, size)[:] = observation
        else:
            history[:-size] = context.get_discrete_state(self._history_state).get_value()[size:]
            history[-size:] = observation

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        # The output port's cached H_t (the policy's event at this instant has usually evaluated it already).
        discrete_state.get_mutable_vector(self._history_state).SetFromVector(self._history.Eval(context))
        discrete_state.get_mutable_vector(self._filled_state).SetAtIndex(0, 1.0)
