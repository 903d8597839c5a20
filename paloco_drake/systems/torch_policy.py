"""Runs a torch policy module at 50 Hz and holds its joint targets (a zero-order hold)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from pydrake.systems.framework import Context, DiscreteValues, InputPort, LeafSystem, OutputPort

from paloco_drake.action import joint_targets_from_action
from paloco_drake.models.go1 import constants
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.systems.network import torch_inference_threads


class TorchPolicy(LeafSystem):
    """a_t = module(H_t) and q* = q_default + scaled a_t, updated by a periodic discrete event.

    The module takes a float32 tensor of shape (1, HISTORY_LENGTH, 45), oldest observation
    first, and returns the action, shape (1, 12). Action and joint targets live in discrete
    state and are updated only by the policy event (period 20 ms, plus once at
    initialization), so both outputs are a true zero-order hold with no direct feedthrough.

    .. pydrake_system::
        name: TorchPolicy
        input_ports:
        - observation_history    # H_t (HISTORY_LENGTH x 45, flattened), oldest first
        output_ports:
        - joint_target           # q*, rad, joint order
        - action                 # a_t, policy units (the next o_t's last action)
    """

    def __init__(
        self,
        module: torch.nn.Module,
        period: float = constants.POLICY_TIME_STEP,
        offset: float = 0.0,
        action_to_joint_targets: Callable[[np.ndarray], np.ndarray] = joint_targets_from_action,
        history_length: int = HISTORY_LENGTH,
    ):
        super().__init__()
        self._module = module.eval()
        self._action_to_joint_targets = action_to_joint_targets
        self._history_shape = (1, history_length, OBSERVATION_SIZE)
        self._history = self.DeclareVectorInputPort("observation_history", history_length * OBSERVATION_SIZE)
        self._action_state = self.DeclareDiscreteState(np.zeros(constants.NUM_JOINTS))
        self._joint_target_state = self.DeclareDiscreteState(action_to_joint_targets(np.zeros(constants.NUM_JOINTS)))
        self._joint_target = self.DeclareStateOutputPort("joint_target", self._joint_target_state)
        self._action = self.DeclareStateOutputPort("action", self._action_state)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=offset, update=self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)

    def get_observation_history_input_port(self) -> InputPort:
        return self._history

    def get_joint_target_output_port(self) -> OutputPort:
        return self._joint_target

    def get_action_output_port(self) -> OutputPort:
        return self._action

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        history = torch.as_tensor(self._history.Eval(context), dtype=torch.float32).reshape(self._history_shape)
        with torch_inference_threads, torch.inference_mode():  # one thread for a batch of one (network.py)
            action = self._module(history).reshape(-1).double().numpy()
        if action.shape != (constants.NUM_JOINTS,) or not np.all(np.isfinite(action)):
            raise RuntimeError(f"the policy returned {action!r}; expected {constants.NUM_JOINTS} finite numbers")
        discrete_state.get_mutable_vector(self._action_state).SetFromVector(action)
        discrete_state.get_mutable_vector(self._joint_target_state).SetFromVector(self._action_to_joint_targets(action))
