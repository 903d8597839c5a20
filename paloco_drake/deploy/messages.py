"""The Go1 LCM bridge's messages: channels, checked decoding, and the conversions to the project's conventions.

The message classes are lcm-gen's, generated from the project's own ``lcmtypes/*.lcm`` (``lcm-gen -p --ppath
paloco_drake/deploy paloco_drake/deploy/lcmtypes/*.lcm``; tests/test_deploy_messages.py regenerates them and
compares). LCM's fingerprint hashes the field names and types only, so these classes interoperate with any bridge
built from the same field lists.

Conventions, checked here against the project's constants rather than assumed:

- motors: the bridge sends Unitree's motor order, FR, FL, RR, RL x (hip, thigh, calf). ``MOTOR_NAMES`` spells it
  out and ``JOINT_FROM_MOTOR`` is found by name against ``constants.JOINT_NAMES`` (it is the identity today, and
  a change of either order changes it, not a silent mislabel). The signs are +1: go1.xml is Unitree's Go1 (its
  axes, its joint ranges, which ``constants`` holds), so a measured angle is the model's angle.
- orientation: ``quat`` is the IMU's q_WB in Unitree's w, x, y, z order, the project's order
  (``paloco_drake.rotations``); ``omegaBody`` is the gyroscope, w_WB_B (trunk frame), what o_t reads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.lcm import SerializerInterface

from paloco_drake.deploy.lcmtypes import (
    leg_control_data_lcmt,
    pd_tau_targets_lcmt,
    rc_command_lcmt,
    state_estimator_lcmt,
)
from paloco_drake.models.go1 import constants

STATE_CHANNEL = "state_estimator_data"
"""Bridge -> controller: the trunk's IMU state (state_estimator_lcmt), every bridge loop."""
LEG_CHANNEL = "leg_control_data"
"""Bridge -> controller: the motors' angles, rates and torque estimates (leg_control_data_lcmt), every loop."""
REMOTE_CHANNEL = "rc_command"
"""Bridge -> controller: the remote's sticks, buttons and switches (rc_command_lcmt), every loop."""
TARGETS_CHANNEL = "pd_plustau_targets"
"""Controller -> bridge: each motor's PD targets, gains and feed-forward torque (pd_tau_targets_lcmt)."""

MESSAGE_TYPES: dict[str, type] = {
    STATE_CHANNEL: state_estimator_lcmt,
    LEG_CHANNEL: leg_control_data_lcmt,
    REMOTE_CHANNEL: rc_command_lcmt,
    TARGETS_CHANNEL: pd_tau_targets_lcmt,
}
"""The one message type each channel carries."""

MOTOR_NAMES: tuple[str, ...] = tuple(
    f"{leg}_{kind}" for leg in ("FR", "FL", "RR", "RL") for kind in ("hip", "thigh", "calf")
)
"""Unitree's motor order, as the bridge sends and takes its 12-entry arrays."""
MOTOR_SIGNS = np.ones(constants.NUM_JOINTS)
"""Per motor (Unitree order), the sign that turns a motor angle into the model joint's angle (module docstring)."""
JOINT_FROM_MOTOR = np.array([MOTOR_NAMES.index(name.removesuffix("_joint")) for name in constants.JOINT_NAMES])
"""joint_values = (motor_values * MOTOR_SIGNS)[JOINT_FROM_MOTOR]: the project's joint k is motor JOINT_FROM_MOTOR[k]."""


def joints_from_motors(motor_values) -> np.ndarray:
    """A 12-vector in Unitree's motor order as the project's joint order (with MOTOR_SIGNS)."""
    return (np.asarray(motor_values, dtype=float) * MOTOR_SIGNS)[JOINT_FROM_MOTOR]


def motors_from_joints(joint_values) -> np.ndarray:
    """A 12-vector in the project's joint order as Unitree's motor order (the inverse of joints_from_motors)."""
    motor_values = np.empty(constants.NUM_JOINTS)
    motor_values[JOINT_FROM_MOTOR] = np.asarray(joint_values, dtype=float)
    return motor_values * MOTOR_SIGNS


def _fixed_size(message_type: type) -> int:
    """Bytes of an encoded message of a type with fixed-size fields only: the 8-byte fingerprint and the fields."""
    return len(message_type().encode())


MESSAGE_SIZES: dict[str, int] = {channel: _fixed_size(kind) for channel, kind in MESSAGE_TYPES.items()}
"""Encoded bytes of each channel's message (every field has a fixed size, so any other length is a bad message)."""


@dataclass(frozen=True)
class ReceivedMessage:
    """What a subscriber holds for its channel: the newest message, or why the newest bytes were refused."""

    message: object | None
    """The decoded message; None before the first one and after a refused one."""
    error: str | None = None
    """One line saying why the newest bytes are not this channel's message (None: they are)."""
    sequence: int = 0
    """How many messages the subscriber has taken in (0: none yet); it changes with each new one."""
    receive_time: float = -np.inf
    """s, on the receiving Diagram's clock: when the newest one was taken in (-inf: never)."""
    refused: int = 0
    """How many messages were refused so far (a refused one followed by a good one still counts, if the Simulator
    stepped between them: CheckedMessageSerializer)."""
    last_refusal: str | None = None
    """Why the newest refused one was refused."""


class ReceiptClock:
    """The clock a subscriber stamps messages with: the time of the Context it is bound to (the Simulator's).

    A Diagram's subscribers take messages in during an update event, when the root Context's time is the
    time of receipt; binding the clock to that Context makes message ages exact on the Diagram's own clock,
    the wall clock in a real-time run and the simulated one in a test.
    """

    def __init__(self) -> None:
        self._now: Callable[[], float] | None = None

    def bind(self, context) -> None:
        self._now = context.get_time

    def now(self) -> float:
        if self._now is None:
            raise RuntimeError("bind the ReceiptClock to the Diagram's root Context before running it")
        return float(self._now())


def message_problem(channel: str, data: bytes) -> str | None:
    """Why `data` is not an encoded message of `channel`'s type (None: it is)."""
    message_type = MESSAGE_TYPES[channel]
    expected = MESSAGE_SIZES[channel]
    if len(data) != expected:
        return f"bad message on {channel}: {len(data)} bytes, a {message_type.__name__} has {expected}"
    fingerprint = message_type._get_packed_fingerprint()
    if data[:8] != fingerprint:
        found = next(
            (kind.__name__ for kind in MESSAGE_TYPES.values() if kind._get_packed_fingerprint() == data[:8]), None
        )
        what = f"a {found}" if found is not None else f"fingerprint {data[:8].hex()}"
        return f"bad message on {channel}: {what}, not a {message_type.__name__}"
    return None


class CheckedMessageSerializer(SerializerInterface):
    """A Drake LCM serializer that refuses, rather than raises on, bytes that are not its channel's message.

    Drake's own PySerializer raises out of the Simulator on a wrong fingerprint (and reads a short or long
    buffer as far as it goes); this one gives the subscriber a ReceivedMessage with the reason instead, so the
    safety supervisor sees a bad message as a fault and holds the robot in damping. A message with a NaN or an
    infinity in a field is refused too. Each message is stamped with a sequence number and its time of receipt
    (``clock``), and the count of refused ones, so that one bad message between good ones is still seen (if Drake
    deserializes it: below).

    State outside the Context: the sequence number, the refused count and the last refusal are counted in this
    Python object, and each ReceivedMessage (the subscriber's abstract state, in the Context) carries a copy. Why:
    Drake calls Deserialize(bytes, value) without a Context, and SerializerInterface says nothing of what `value`
    holds on entry (Drake's LcmSubscriberSystem passes its current state, the previous ReceivedMessage, but that is
    its implementation, not the interface), so a count across messages has nowhere else to live. The supervisor
    compares the copies with the counts it saw last, in its own state (``refused_seen``). So: one serializer per
    subscriber; a Context made afresh for the same Diagram, or a Simulator reset, keeps the counts (build a new
    Diagram for a new run); and they count what Drake deserializes, which is not every message: the subscriber
    keeps only the newest bytes received between two Simulator steps, so a message followed by another on its
    channel before the next step is never seen here (the bridge sends ten a channel in a 20 ms period, and the
    controller's Simulator steps at its few events in it).
    """

    def __init__(self, channel: str, clock: ReceiptClock | None = None):
        SerializerInterface.__init__(self)
        if channel not in MESSAGE_TYPES:
            raise ValueError(f"no message type for channel {channel!r}; known: {', '.join(MESSAGE_TYPES)}")
        self._channel, self._type = channel, MESSAGE_TYPES[channel]
        self._clock = clock
        self._sequence = 0
        self._refused = 0
        self._last_refusal: str | None = None

    def __repr__(self) -> str:
        return f"CheckedMessageSerializer({self._channel!r})"

    def CreateDefaultValue(self) -> AbstractValue:
        return AbstractValue.Make(ReceivedMessage(None))

    def Deserialize(self, buffer: bytes, abstract_value: AbstractValue) -> None:
        self._sequence += 1
        data = bytes(buffer)
        problem = message_problem(self._channel, data)
        message = self._type.decode(data) if problem is None else None
        if message is not None and non_finite_fields(message):
            problem, message = f"non-finite value in {self._channel}: {', '.join(non_finite_fields(message))}", None
        if problem is not None:
            self._refused += 1
            self._last_refusal = problem
        receive_time = self._clock.now() if self._clock is not None else -np.inf
        abstract_value.set_value(
            ReceivedMessage(message, problem, self._sequence, receive_time, self._refused, self._last_refusal)
        )

    def Serialize(self, abstract_value: AbstractValue) -> bytes:
        message = abstract_value.get_value()
        if not isinstance(message, self._type):
            raise TypeError(f"{self._channel} carries {self._type.__name__}, got {type(message).__name__}")
        return message.encode()


def non_finite_fields(message) -> list[str]:
    """Names of a message's float fields that hold a NaN or an infinity."""
    bad = []
    for name, type_name in zip(message.__slots__, message.__typenames__):
        if type_name in ("float", "double") and not np.all(np.isfinite(np.asarray(getattr(message, name), float))):
            bad.append(name)
    return bad


@dataclass(frozen=True)
class MeasuredState:
    """What o_t and the safety checks need from the bridge's messages, in the project's conventions."""

    quaternion_WB: np.ndarray
    """The IMU's trunk orientation, w x y z."""
    w_WB_B: np.ndarray
    """rad/s; the gyroscope, trunk frame."""
    joint_positions: np.ndarray
    """rad, project joint order."""
    joint_velocities: np.ndarray
    """rad/s, project joint order."""


MEASURED_STATE_SIZE = 4 + 3 + 2 * constants.NUM_JOINTS


def measured_state(state_message: state_estimator_lcmt, leg_message: leg_control_data_lcmt) -> MeasuredState:
    """The MeasuredState of a state_estimator and a leg_control message."""
    return MeasuredState(
        quaternion_WB=np.asarray(state_message.quat, dtype=float),
        w_WB_B=np.asarray(state_message.omegaBody, dtype=float),
        joint_positions=joints_from_motors(leg_message.q),
        joint_velocities=joints_from_motors(leg_message.qd),
    )


def encode_measured_state(state: MeasuredState) -> np.ndarray:
    """[q_WB (4), w_WB_B (3), joint positions (12), joint velocities (12)], the vector the Diagram carries."""
    return np.concatenate([state.quaternion_WB, state.w_WB_B, state.joint_positions, state.joint_velocities])


def decode_measured_state(vector: np.ndarray) -> MeasuredState:
    n = constants.NUM_JOINTS
    vector = np.asarray(vector, dtype=float)
    return MeasuredState(vector[0:4], vector[4:7], vector[7 : 7 + n], vector[7 + n : 7 + 2 * n])


def pd_targets_message(
    q_desired: np.ndarray, kp: np.ndarray, kd: np.ndarray, timestamp_us: int = 0, message_id: int = 0
) -> pd_tau_targets_lcmt:
    """The bridge's command for joint targets q* (rad), Kp and Kd per joint (project order): qd_des = 0, tau_ff = 0."""
    message = pd_tau_targets_lcmt()
    message.q_des = motors_from_joints(q_desired).tolist()
    message.qd_des = [0.0] * constants.NUM_JOINTS
    message.tau_ff = [0.0] * constants.NUM_JOINTS
    message.kp = motors_from_joints(np.broadcast_to(kp, constants.NUM_JOINTS)).tolist()
    message.kd = motors_from_joints(np.broadcast_to(kd, constants.NUM_JOINTS)).tolist()
    message.timestamp_us = int(timestamp_us)
    message.id = int(message_id)
    return message
