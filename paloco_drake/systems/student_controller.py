"""The deployable policy as a chain of systems: E^H -> pi^S (-> R) -> the action mixer's zero-order hold.

    observation_history -> HistoryEncoder --latent--> StudentActor --student_action--> ActionMixer -> joint_target
    observation ----------------------------------------^   |                            ^          -> action
                                                            v                            |
                                                 Residual --residual_action--------------+

The encoder, actor and residual have no state (they are evaluated when the mixer's 50 Hz event
reads them); the mixer holds the combined action a_s + 0.4 a_r, clipped at the policy's action_clip,
and its q* = q_default + s (0.25 a_s + 0.1 a_r) in discrete state (``paloco_drake.action``).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context, DiscreteValues, InputPort, LeafSystem, OutputPort

from paloco_drake.action import (
    DEFAULT_ACTION_CLIP,
    clip_action,
    combined_action,
    joint_targets_from_action,
    validated_action_clip,
)
from paloco_drake.models.go1 import constants
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.systems.network import NetworkFunction, NetworkSystem, inference_threads


class HistoryEncoder(NetworkSystem):
    """l_t = E^H(H_t).

    .. pydrake_system::
        name: HistoryEncoder
        input_ports:
        - observation_history    # H_t (history_length x 45, flattened), oldest first
        output_ports:
        - latent                 # l_t, the student's estimate of the teacher's latent
    """

    def __init__(self, network: NetworkFunction, history_length: int = HISTORY_LENGTH):
        super().__init__(network, [("observation_history", history_length * OBSERVATION_SIZE)], "latent")

    def get_observation_history_input_port(self) -> InputPort:
        return self.input_port("observation_history")

    def get_latent_output_port(self) -> OutputPort:
        return self.output_port()


class LatentActor(NetworkSystem):
    """output = network(o_t, l_t): the student actor pi^S, the residual R or the teacher's pi^T.

    .. pydrake_system::
        name: LatentActor
        input_ports:
        - observation    # o_t (45)
        - latent         # l_t
        output_ports:
        - action         # (output_name) policy units, joint order
    """

    def __init__(self, network: NetworkFunction, latent_size: int, output_name: str = "action"):
        super().__init__(network, [("observation", OBSERVATION_SIZE), ("latent", latent_size)], output_name)

    def get_observation_input_port(self) -> InputPort:
        return self.input_port("observation")

    def get_latent_input_port(self) -> InputPort:
        return self.input_port("latent")

    def get_action_output_port(self) -> OutputPort:
        return self.output_port()


class StudentActor(LatentActor):
    """a_s = pi^S(o_t, l_t); output port ``student_action``."""

    def __init__(self, network: NetworkFunction, latent_size: int):
        super().__init__(network, latent_size, "student_action")


class Residual(LatentActor):
    """a_r = R(o_t, l_t); output port ``residual_action``."""

    def __init__(self, network: NetworkFunction, latent_size: int):
        super().__init__(network, latent_size, "residual_action")


class ActionMixer(LeafSystem):
    """Holds the combined action a = clip(a_s + 0.4 a_r) and q* = q_default + s 0.25 a, updated by a periodic event.

    Without a residual (MEFA, SEFA, Robust, teachers) a_r = 0. The combined action is clipped to
    +-action_clip (the policy file's, as the training env clipped) before both outputs. Both are discrete state,
    updated only by the policy event (period 20 ms, plus once at initialization): a zero-order
    hold with no direct feedthrough, so the observation's last action can read it.

    .. pydrake_system::
        name: ActionMixer
        input_ports:
        - student_action     # a_s, policy units
        - residual_action    # a_r, policy units (only with has_residual)
        output_ports:
        - joint_target       # q*, rad, joint order
        - action             # clip(a_s + (0.1 / 0.25) a_r): the last action of the next o_t
    """

    def __init__(
        self,
        has_residual: bool,
        period: float = constants.POLICY_TIME_STEP,
        offset: float = 0.0,
        action_clip: float = DEFAULT_ACTION_CLIP,
    ):
        super().__init__()
        self._has_residual = bool(has_residual)
        self._action_clip = validated_action_clip(action_clip)
        self._student_action = self.DeclareVectorInputPort("student_action", constants.NUM_JOINTS)
        self._residual_action = (
            self.DeclareVectorInputPort("residual_action", constants.NUM_JOINTS) if has_residual else None
        )
        zero = np.zeros(constants.NUM_JOINTS)
        self._action_state = self.DeclareDiscreteState(zero)
        self._joint_target_state = self.DeclareDiscreteState(joint_targets_from_action(zero))
        self._joint_target = self.DeclareStateOutputPort("joint_target", self._joint_target_state)
        self._action = self.DeclareStateOutputPort("action", self._action_state)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=offset, update=self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)

    @property
    def has_residual(self) -> bool:
        return self._has_residual

    @property
    def action_clip(self) -> float:
        return self._action_clip

    def get_student_action_input_port(self) -> InputPort:
        return self._student_action

    def get_residual_action_input_port(self) -> InputPort:
        if self._residual_action is None:
            raise RuntimeError("this ActionMixer has no residual input (has_residual=False)")
        return self._residual_action

    def get_joint_target_output_port(self) -> OutputPort:
        return self._joint_target

    def get_action_output_port(self) -> OutputPort:
        return self._action

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        # The networks upstream are evaluated here: one thread setting for all of them (inference_threads is
        # re-entrant, so each MatrixMlp call inside costs no threadpoolctl call of its own).
        with inference_threads:
            student = self._student_action.Eval(context)
            residual = self._residual_action.Eval(context) if self._residual_action is not None else None
        action = clip_action(combined_action(student, residual), self._action_clip)
        discrete_state.get_mutable_vector(self._action_state).SetFromVector(action)
        discrete_state.get_mutable_vector(self._joint_target_state).SetFromVector(joint_targets_from_action(action))
