"""The safety layer between the policy and the robot: a small explicit state machine and its checks.

Modes::

    DAMPING --stand--> STANDING_UP --(stand_up_duration)--> STANDING --walk--> WALKING
       ^                                                                         |
       +------------- any fault, or the stop input, from every mode -------------+

- DAMPING: Kp = 0 and a damping Kd on every joint; where the controller starts, and where every fault puts it.
  It is left only on a stand request while no fault is visible (a request made during a fault is refused).
- STANDING_UP: the targets move from the measured pose (taken when the request is accepted) to the default pose,
  linearly over ``stand_up_duration``, with the training's Kp and Kd; then STANDING holds the default pose.
- WALKING: the policy's q*; entered only on an explicit walk request while STANDING.

Faults (``SafetySupervisor.fault``): a message that is not its channel's type or size; no state or leg message
within ``state_timeout`` (and no remote message within ``remote_timeout`` when the remote gives the commands); a
NaN or infinity in a message or in the policy's q* (in every mode: a policy gone non-finite is not stood up, and
its networks pass a non-finite output on as NaN rather than raising); a trunk tilted more than ``tilt_limit`` from
upright; a joint past its range by more than ``joint_limit_tolerance``; the stop input (the operator's, or a remote
stop switch). The machine latches a fault into DAMPING at its next 50 Hz tick, and the motor command it outputs is
DAMPING's as soon as the fault is visible on its inputs, so the next targets message already damps.

Every target is clamped to the joint ranges widened by ``target_range_margin`` and to a largest change per 50 Hz
step from the last command (``max_target_step``). The margin's default is tau_max / Kp: the shipped policies press
their calves against the stops with targets up to 0.6 rad past them when walking (1.2 rad under a kick), and a
target further past a stop than tau_max / Kp adds no torque there (the PD saturates), so this is the tightest range
that leaves the trained behaviour alone (clamped to the bare ranges, paloco walks 0.93 m/s instead of 1.08 at a
1 m/s command, over LCM with the simulated robot).
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort, State

from paloco_drake.deploy.messages import (
    LEG_CHANNEL,
    MEASURED_STATE_SIZE,
    REMOTE_CHANNEL,
    STATE_CHANNEL,
    ReceivedMessage,
    decode_measured_state,
)
from paloco_drake.models.go1 import constants
from paloco_drake.observation import projected_gravity


class Mode(enum.IntEnum):
    DAMPING = 0
    STANDING_UP = 1
    STANDING = 2
    WALKING = 3


class Request(enum.IntEnum):
    """An operator's or the remote's request.

    The operator's are events: each one (a key typed, an ``--at`` entry) comes with a new sequence number on the
    operator_request port and acts once, at the next tick, the same request again included (a second stand after
    a fault stands up again, or is refused while the fault lasts). The remote's are its switches' levels: one acts
    when the switches' request changes to it.
    """

    NONE = 0
    STAND = 1
    WALK = 2
    STOP = 3
    """Held, not only an edge: damping for as long as it is the operator's latest request or a stop switch is on."""


REMOTE_STAND_SWITCH = "left_upper_switch"
REMOTE_WALK_SWITCH = "right_upper_switch"
REMOTE_STOP_SWITCHES = (
    "left_lower_left_switch",
    "left_lower_right_switch",
    "right_lower_left_switch",
    "right_lower_right_switch",
)
"""The rc_command switches this controller reads (its own choice, not the bridge's: check them on the remote)."""


def remote_request(remote_message) -> Request:
    """The request a remote's switches make: stop over walk over stand, NONE when no switch is held."""
    if any(getattr(remote_message, name) != 0 for name in REMOTE_STOP_SWITCHES):
        return Request.STOP
    if getattr(remote_message, REMOTE_WALK_SWITCH) != 0:
        return Request.WALK
    if getattr(remote_message, REMOTE_STAND_SWITCH) != 0:
        return Request.STAND
    return Request.NONE


@dataclass(frozen=True)
class SafetyConfig:
    state_timeout: float = 0.05
    """s; the state and leg channels must each bring a message within this (the bridge sends one every 2 ms)."""
    remote_timeout: float = 0.2
    """s; the same for rc_command, when the remote gives the commands."""
    tilt_limit: float = np.radians(50.0)
    """rad; the trunk's z axis may be at most this far from the world's (a 16.6 N s kick tilts it 31 deg)."""
    joint_limit_tolerance: float = 0.1
    """rad; how far past its range a measured joint may be (walking presses the calves against their stops)."""
    damping_kd: float = 1.0
    """N m s/rad; DAMPING's Kd on every joint."""
    stand_up_duration: float = 1.5
    """s; STANDING_UP's move from the measured to the default pose."""
    max_target_step: tuple[float, ...] = tuple(constants.VELOCITY_LIMITS * 2.0 * constants.POLICY_TIME_STEP)
    """rad per 50 Hz step, joint order; the largest change of a target from the last command (twice what the
    joint's velocity limit covers in a step: the shipped policy's q* moves up to 3 times that under a kick)."""
    target_range_margin: tuple[float, ...] = tuple(constants.TORQUE_LIMITS / constants.KP)
    """rad, joint order; how far past each joint's range a target may go (module docstring)."""
    use_remote: bool = False
    """The remote gives the commands and requests (rc_command must then be fresh); otherwise the operator's ports."""

    def __post_init__(self) -> None:
        for name in ("state_timeout", "remote_timeout", "tilt_limit", "damping_kd", "stand_up_duration"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {value}")
        if not (np.isfinite(self.joint_limit_tolerance) and self.joint_limit_tolerance >= 0.0):
            raise ValueError(f"joint_limit_tolerance must be >= 0 and finite, got {self.joint_limit_tolerance}")
        steps = np.asarray(self.max_target_step, dtype=float)
        if steps.shape != (constants.NUM_JOINTS,) or not (np.all(np.isfinite(steps)) and np.all(steps > 0.0)):
            raise ValueError(f"max_target_step must be {constants.NUM_JOINTS} positive finite values, got {steps}")
        margin = np.asarray(self.target_range_margin, dtype=float)
        if margin.shape != (constants.NUM_JOINTS,) or not (np.all(np.isfinite(margin)) and np.all(margin >= 0.0)):
            raise ValueError(f"target_range_margin must be {constants.NUM_JOINTS} finite values >= 0, got {margin}")


@dataclass(frozen=True)
class SupervisorState:
    """The state machine's abstract state in the Context."""

    mode: Mode = Mode.DAMPING
    reason: str = "start"
    """Why the machine is in its mode (the fault, or the request)."""
    mode_start_time: float = 0.0
    """s; when it entered its mode."""
    stand_start_pose: np.ndarray | None = None
    """rad, joint order; STANDING_UP's starting targets."""
    last_command_q: np.ndarray | None = None
    """rad, joint order; the targets in effect before this tick (None in DAMPING: start from the measured pose)."""
    refused_seen: tuple[int, ...] = (0, 0, 0)
    """Refused messages counted so far on the state, leg and remote channels (a new one is a fault)."""
    operator_request_sequence: float = 0.0
    """The sequence number of the operator's request last taken (a new one on the port is a new request)."""
    last_remote_request: Request = Request.NONE
    transitions: tuple[tuple[float, Mode, str], ...] = field(default_factory=tuple)
    """(t s, new mode, reason) of every change of mode, and of every refused request (with the current mode)."""


def fault_kind(reason: str) -> str:
    """A fault's message without its numbers: a stale stream's growing age or a lying robot's tilt is one fault,
    recorded once in the transitions, not at every tick."""
    return re.sub(r"[-+]?\d+(\.\d+)?", "#", reason)


MOTOR_COMMAND_SIZE = 3 * constants.NUM_JOINTS
"""[q_des (12), kp (12), kd (12)], joint order."""


class SafetySupervisor(LeafSystem):
    """The deploy controller's state machine (module docstring) and the motor command it allows.

    .. pydrake_system::
        name: SafetySupervisor
        input_ports:
        - state_message       # ReceivedMessage of state_estimator_data
        - leg_message         # ReceivedMessage of leg_control_data
        - remote_message      # ReceivedMessage of rc_command
        - measured_state      # [q_WB wxyz, w_WB_B rad/s, q rad, v rad/s] (MeasuredStateDecoder), joint order
        - policy_joint_target # the policy's q*, rad, joint order (held between its ticks)
        - policy_action       # the policy's action, policy units (held)
        - requested_command   # [vx m/s, vy m/s, wz rad/s] from the operator or the remote
        - operator_request    # [a Request value, its sequence number] (a tethered operator's keyboard or script)
        output_ports:
        - motor_command       # [q_des rad, kp N m/rad, kd N m s/rad] x 12, joint order
        - command             # requested_command while WALKING, else zero
        - last_action         # policy_action while WALKING, else zero: the last action of the next o_t
        - mode                # the Mode value
        - status              # SupervisorState (abstract)
    """

    def __init__(self, config: SafetyConfig, period: float, offset: float):
        super().__init__()
        self._config = config
        self._max_step = np.asarray(config.max_target_step, dtype=float)
        margin = np.asarray(config.target_range_margin, dtype=float)
        self._target_low = constants.JOINT_LOWER_LIMITS - margin
        self._target_high = constants.JOINT_UPPER_LIMITS + margin
        n = constants.NUM_JOINTS
        message = AbstractValue.Make(ReceivedMessage(None))
        self._state_message = self.DeclareAbstractInputPort("state_message", message)
        self._leg_message = self.DeclareAbstractInputPort("leg_message", message)
        self._remote_message = self.DeclareAbstractInputPort("remote_message", message)
        self._measured_state = self.DeclareVectorInputPort("measured_state", MEASURED_STATE_SIZE)
        self._policy_joint_target = self.DeclareVectorInputPort("policy_joint_target", n)
        self._policy_action = self.DeclareVectorInputPort("policy_action", n)
        self._requested_command = self.DeclareVectorInputPort("requested_command", 3)
        self._operator_request = self.DeclareVectorInputPort("operator_request", 2)
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(SupervisorState()))
        self._motor_command = self.DeclareVectorOutputPort(
            "motor_command", MOTOR_COMMAND_SIZE, self._calc_motor_command
        )
        self._command = self.DeclareVectorOutputPort("command", 3, self._calc_command)
        self._last_action = self.DeclareVectorOutputPort("last_action", n, self._calc_last_action)
        self._mode = self.DeclareVectorOutputPort("mode", 1, self._calc_mode)
        self._status = self.DeclareStateOutputPort("status", self._state_index)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=period, offset_sec=offset, update=self._tick)

    @property
    def config(self) -> SafetyConfig:
        return self._config

    def get_state_message_input_port(self) -> InputPort:
        return self._state_message

    def get_leg_message_input_port(self) -> InputPort:
        return self._leg_message

    def get_remote_message_input_port(self) -> InputPort:
        return self._remote_message

    def get_measured_state_input_port(self) -> InputPort:
        return self._measured_state

    def get_policy_joint_target_input_port(self) -> InputPort:
        return self._policy_joint_target

    def get_policy_action_input_port(self) -> InputPort:
        return self._policy_action

    def get_requested_command_input_port(self) -> InputPort:
        return self._requested_command

    def get_operator_request_input_port(self) -> InputPort:
        return self._operator_request

    def get_motor_command_output_port(self) -> OutputPort:
        return self._motor_command

    def get_command_output_port(self) -> OutputPort:
        return self._command

    def get_last_action_output_port(self) -> OutputPort:
        """The policy's action (policy units, the mixer's clipped one) while WALKING, else zero: the last action o_t
        reads, as in training. It is the policy's action before this supervisor's clamps of q* (target range,
        largest step), not necessarily what the robot was sent."""
        return self._last_action

    def get_mode_output_port(self) -> OutputPort:
        return self._mode

    def get_status_output_port(self) -> OutputPort:
        return self._status

    def supervisor_state(self, context: Context) -> SupervisorState:
        return context.get_abstract_state(self._state_index).get_value()

    def _message_ports(self) -> tuple[InputPort, InputPort, InputPort]:
        return self._state_message, self._leg_message, self._remote_message

    def _operator_request_value(self, context: Context) -> tuple[Request, float]:
        """(the operator's latest request, its sequence number)."""
        value, sequence = (float(entry) for entry in self._operator_request.Eval(context))
        return (Request(int(value)) if value in (0.0, 1.0, 2.0, 3.0) else Request.NONE), sequence

    def fault(self, context: Context) -> str | None:
        """The first fault visible on the inputs at the context's time (None: none), in the module's order."""
        config, now = self._config, context.get_time()
        seen = self.supervisor_state(context).refused_seen
        channels = [(STATE_CHANNEL, self._state_message, config.state_timeout, seen[0])]
        channels.append((LEG_CHANNEL, self._leg_message, config.state_timeout, seen[1]))
        if config.use_remote:
            channels.append((REMOTE_CHANNEL, self._remote_message, config.remote_timeout, seen[2]))
        for channel, port, timeout, refused_seen in channels:
            received: ReceivedMessage = port.Eval(context)
            if received.error is not None:
                return received.error
            if received.refused > refused_seen:
                return received.last_refusal
            if received.sequence == 0:
                return f"no message on {channel} yet"
            age = now - received.receive_time
            if not age <= timeout:
                return f"stale {channel}: no message for {age * 1e3:.0f} ms (timeout {timeout * 1e3:.0f} ms)"
        if self._operator_request_value(context)[0] == Request.STOP:
            return "stop input (operator)"
        if config.use_remote and remote_request(self._remote_message.Eval(context).message) == Request.STOP:
            return "stop input (remote)"
        measured = decode_measured_state(self._measured_state.Eval(context))
        norm = float(np.linalg.norm(measured.quaternion_WB))
        if not 0.9 < norm < 1.1:
            return f"the IMU quaternion is not a unit quaternion (norm {norm:.3f})"
        tilt = float(np.arccos(np.clip(-projected_gravity(measured.quaternion_WB)[2], -1.0, 1.0)))
        if tilt > config.tilt_limit:
            return f"trunk tilted {np.degrees(tilt):.0f} deg, past the {np.degrees(config.tilt_limit):.0f} deg limit"
        q = measured.joint_positions
        tolerance = config.joint_limit_tolerance
        past = (q < constants.JOINT_LOWER_LIMITS - tolerance) | (q > constants.JOINT_UPPER_LIMITS + tolerance)
        if past.any():
            k = int(np.argmax(past))
            return (
                f"{constants.JOINT_NAMES[k]} at {q[k]:.3f} rad, past its range [{constants.JOINT_LOWER_LIMITS[k]}, "
                f"{constants.JOINT_UPPER_LIMITS[k]}] by more than {tolerance} rad"
            )
        # In every mode, not only WALKING: the policy runs in all of them, and one whose q* is not finite must
        # not be stood up and handed the robot (its networks pass a non-finite output on as NaN).
        if not np.all(np.isfinite(self._policy_joint_target.Eval(context))):
            return "the policy's q* is not finite"
        return None

    def _desired_targets(self, context: Context, state: SupervisorState, measured_q: np.ndarray) -> np.ndarray:
        if state.mode == Mode.STANDING_UP:
            progress = np.clip((context.get_time() - state.mode_start_time) / self._config.stand_up_duration, 0.0, 1.0)
            return state.stand_start_pose + progress * (constants.DEFAULT_JOINT_ANGLES - state.stand_start_pose)
        if state.mode == Mode.STANDING:
            return constants.DEFAULT_JOINT_ANGLES.copy()
        return np.asarray(self._policy_joint_target.Eval(context), dtype=float)

    def motor_command(self, context: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_des, kp, kd), joint order: DAMPING's whenever the mode is DAMPING or a fault is visible."""
        state = self.supervisor_state(context)
        n = constants.NUM_JOINTS
        measured_q = np.nan_to_num(decode_measured_state(self._measured_state.Eval(context)).joint_positions)
        if state.mode == Mode.DAMPING or self.fault(context) is not None:
            return measured_q, np.zeros(n), np.full(n, self._config.damping_kd)
        desired = np.clip(self._desired_targets(context, state, measured_q), self._target_low, self._target_high)
        last = state.last_command_q if state.last_command_q is not None else measured_q
        q_des = np.clip(desired, last - self._max_step, last + self._max_step)
        return q_des, np.full(n, constants.KP), np.full(n, constants.KD)

    def _calc_motor_command(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(np.concatenate(self.motor_command(context)))

    def _calc_command(self, context: Context, output: BasicVector) -> None:
        walking = self.supervisor_state(context).mode == Mode.WALKING
        command = np.nan_to_num(self._requested_command.Eval(context)) if walking else np.zeros(3)
        output.SetFromVector(command)

    def _calc_last_action(self, context: Context, output: BasicVector) -> None:
        walking = self.supervisor_state(context).mode == Mode.WALKING
        output.SetFromVector(self._policy_action.Eval(context) if walking else np.zeros(constants.NUM_JOINTS))

    def _calc_mode(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(self.supervisor_state(context).mode))

    def _tick(self, context: Context, state: State) -> None:
        old = self.supervisor_state(context)
        now = context.get_time()
        q_des, kp, _ = self.motor_command(context)
        # The command in effect until now: the next targets are clamped to a step from it.
        new = replace(old, last_command_q=q_des if np.any(kp > 0.0) else None)
        operator, sequence = self._operator_request_value(context)
        request = operator if sequence != old.operator_request_sequence else Request.NONE
        refused = tuple(port.Eval(context).refused for port in self._message_ports())
        new = replace(new, operator_request_sequence=sequence, refused_seen=refused)
        if self._config.use_remote:
            received: ReceivedMessage = self._remote_message.Eval(context)
            remote = remote_request(received.message) if received.message is not None else Request.NONE
            if request == Request.NONE and remote != old.last_remote_request:
                request = remote
            new = replace(new, last_remote_request=remote)
        measured_q = decode_measured_state(self._measured_state.Eval(context)).joint_positions
        fault = self.fault(context)

        def enter(mode: Mode, reason: str, **changes) -> SupervisorState:
            return replace(
                new,
                mode=mode,
                reason=reason,
                mode_start_time=now,
                transitions=(*new.transitions, (now, mode, reason)),
                **changes,
            )

        if fault is not None:
            if old.mode != Mode.DAMPING or fault_kind(old.reason) != fault_kind(fault):
                new = enter(Mode.DAMPING, fault, last_command_q=None)
            if request in (Request.STAND, Request.WALK):
                new = replace(new, transitions=(*new.transitions, (now, new.mode, f"{request.name} refused: {fault}")))
        elif request == Request.STAND and old.mode != Mode.STANDING_UP:
            start = old.last_command_q if old.mode == Mode.WALKING and old.last_command_q is not None else measured_q
            new = enter(Mode.STANDING_UP, "stand request", stand_start_pose=np.array(start, dtype=float))
        elif request == Request.WALK and old.mode == Mode.STANDING:
            new = enter(Mode.WALKING, "walk request")
        elif request == Request.WALK and old.mode != Mode.WALKING:
            new = replace(
                new, transitions=(*new.transitions, (now, old.mode, f"WALK refused: stand first ({old.mode.name})"))
            )
        elif old.mode == Mode.STANDING_UP and now - old.mode_start_time >= self._config.stand_up_duration:
            new = enter(Mode.STANDING, "stood up")
        state.get_mutable_abstract_state(self._state_index).set_value(new)
