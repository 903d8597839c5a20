"""The deploy controller: a policy file's systems in a Diagram that talks to the Go1's LCM bridge.

    state_estimator_data --+                                   +--> SafetySupervisor --motor_command--> PdTargetsEncoder
    leg_control_data ------+--> MeasuredStateDecoder --+       |        ^      |                          |
    rc_command -> RemoteCommand (sticks) ---------------|-------+        |      +--command, last_action    v
                                                        v                |      |                 pd_plustau_targets
                                       BridgeObservation (o_t) --> history -> encoder -> actor (-> residual) -> mixer

The policy systems are the evaluation's (``paloco_drake.controller.add_policy_controller``), reading o_t built
with the project's one definition of it (``paloco_drake.observation.proprioceptive_observation``) from the
messages; their networks pass a non-finite output on as NaN instead of raising
(``NetworkSystem.pass_non_finite_outputs``), so that the supervisor damps on it. The messages come and go
through Drake's LCM systems (LcmInterfaceSystem, LcmSubscriberSystem with the checked serializer of
``paloco_drake.deploy.messages``, LcmPublisherSystem).

Timing, per 20 ms period T (h = 5 ms, the plant step the policy was trained with): a wake-up event at T - 3h/4
makes the Simulator take in the newest messages (it reads LCM only between events); the policy and the safety
supervisor tick at T - h/2, the evaluation's policy instant (``paloco_drake.evaluation.policy_event_offset``);
the targets go out at T - h/4, once the tick's updates are done. A simulated robot that publishes each plant
step's state a quarter step after computing it (``paloco_drake.deploy.sim_robot``) then gives the policy the
same state, and its plant the targets at the same step, as the in-process evaluation.
"""

from __future__ import annotations

import time as time_module
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, InputPort, LeafSystem, OutputPort
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem

from paloco_drake.controller import PolicyController, add_policy_controller
from paloco_drake.deploy.lcmtypes import pd_tau_targets_lcmt
from paloco_drake.deploy.messages import (
    LEG_CHANNEL,
    MEASURED_STATE_SIZE,
    REMOTE_CHANNEL,
    STATE_CHANNEL,
    TARGETS_CHANNEL,
    CheckedMessageSerializer,
    MeasuredState,
    ReceiptClock,
    ReceivedMessage,
    decode_measured_state,
    encode_measured_state,
    measured_state,
    pd_targets_message,
)
from paloco_drake.deploy.safety import MOTOR_COMMAND_SIZE, Mode, Request, SafetyConfig, SafetySupervisor
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SIZE, TRAINED_COMMAND_LIMITS, proprioceptive_observation
from paloco_drake.policies import load_policy
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy

CONTROL_PERIOD = constants.POLICY_TIME_STEP
"""s; the policy's and the targets' period, 50 Hz."""
PLANT_STEP = constants.SIMULATION_TIME_STEP
TICK_OFFSET = CONTROL_PERIOD - 0.5 * PLANT_STEP
"""s; the policy and supervisor tick (module docstring)."""
PUBLISH_OFFSET = CONTROL_PERIOD - 0.25 * PLANT_STEP
"""s; the targets message, after the tick."""
WAKE_OFFSET = CONTROL_PERIOD - 0.75 * PLANT_STEP
"""s; the wake-up that takes in the newest messages before the tick."""


class PolicyNotDeployable(ValueError):
    """A policy that the robot cannot run; the message says why and what to give instead."""


def deployable_policy(policy: torch.nn.Module | str) -> StudentPolicy | ResidualPolicy:
    """The policy module if it runs from the proprioceptive history alone (a student or PA-LOCO residual file)."""
    module = load_policy(policy) if isinstance(policy, str) else policy
    if not isinstance(module, (StudentPolicy, ResidualPolicy)):
        name = policy if isinstance(policy, str) else type(module).__name__
        kind = "a teacher" if type(module).__name__ == "TeacherPolicy" else f"a {type(module).__name__}"
        raise PolicyNotDeployable(
            f"policy {name!r} is {kind}, not deployable: a robot measures o_t and H_t only, not the privileged "
            "F_t, T_t, S_t a teacher reads; give a student or PA-LOCO policy (robust, sefa, mefa, paloco, or a file)"
        )
    return module


def default_measured_state() -> MeasuredState:
    """Upright, at the default pose, at rest: what the decoder reports for values it does not have."""
    n = constants.NUM_JOINTS
    return MeasuredState(
        np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), constants.DEFAULT_JOINT_ANGLES.copy(), np.zeros(n)
    )


class MeasuredStateDecoder(LeafSystem):
    """The robot's measured state in the project's conventions (messages.measured_state), from the newest messages.

    A value the messages lack (none yet, a refused one) or that is not finite is the default state's, so that
    no NaN reaches the policy's history; the supervisor sees the raw messages and damps on them.

    .. pydrake_system::
        name: MeasuredStateDecoder
        input_ports:
        - state_message     # ReceivedMessage of state_estimator_data
        - leg_message       # ReceivedMessage of leg_control_data
        output_ports:
        - measured_state    # [q_WB wxyz, w_WB_B rad/s, joint positions rad, joint velocities rad/s], joint order
    """

    def __init__(self):
        super().__init__()
        message = AbstractValue.Make(ReceivedMessage(None))
        self._state_message = self.DeclareAbstractInputPort("state_message", message)
        self._leg_message = self.DeclareAbstractInputPort("leg_message", message)
        self._measured_state = self.DeclareVectorOutputPort("measured_state", MEASURED_STATE_SIZE, self._calc)

    def get_state_message_input_port(self) -> InputPort:
        return self._state_message

    def get_leg_message_input_port(self) -> InputPort:
        return self._leg_message

    def get_measured_state_output_port(self) -> OutputPort:
        return self._measured_state

    def _calc(self, context: Context, output: BasicVector) -> None:
        default = encode_measured_state(default_measured_state())
        state_message = self._state_message.Eval(context).message
        leg_message = self._leg_message.Eval(context).message
        if state_message is None or leg_message is None:
            output.SetFromVector(default)
            return
        vector = encode_measured_state(measured_state(state_message, leg_message))
        output.SetFromVector(np.where(np.isfinite(vector), vector, default))


class BridgeObservation(LeafSystem):
    """o_t (``paloco_drake.observation``) from the measured state: the gyroscope's w_WB_B, gravity from the IMU
    quaternion, the joints, the command and the last action.

    .. pydrake_system::
        name: BridgeObservation
        input_ports:
        - measured_state    # MeasuredStateDecoder's output
        - command           # [vx m/s, vy m/s, wz rad/s]
        - last_action       # the policy's last action while walking, else zero (policy units; before the clamps)
        output_ports:
        - observation       # o_t (45), scaled
    """

    def __init__(self):
        super().__init__()
        self._measured_state = self.DeclareVectorInputPort("measured_state", MEASURED_STATE_SIZE)
        self._command = self.DeclareVectorInputPort("command", 3)
        self._last_action = self.DeclareVectorInputPort("last_action", constants.NUM_JOINTS)
        self._observation = self.DeclareVectorOutputPort("observation", OBSERVATION_SIZE, self._calc)

    def get_measured_state_input_port(self) -> InputPort:
        return self._measured_state

    def get_command_input_port(self) -> InputPort:
        return self._command

    def get_last_action_input_port(self) -> InputPort:
        return self._last_action

    def get_observation_output_port(self) -> OutputPort:
        return self._observation

    def _calc(self, context: Context, output: BasicVector) -> None:
        state = decode_measured_state(self._measured_state.Eval(context))
        observation = proprioceptive_observation(
            w_WB_B=state.w_WB_B,
            quaternion_WB_wxyz=state.quaternion_WB,
            command=self._command.Eval(context),
            joint_positions=state.joint_positions,
            joint_velocities=state.joint_velocities,
            last_action=self._last_action.Eval(context),
        )
        output.SetFromVector(np.asarray(observation))


def command_from_sticks(left_stick: Sequence[float], right_stick: Sequence[float]) -> np.ndarray:
    """(vx m/s, vy m/s, wz rad/s) from the remote's sticks, scaled to the trained command range.

    Left stick up (y > 0) walks forward, left stick right (x > 0) walks to the robot's right (-y), right stick
    right turns right (negative yaw rate). A stick value that is not finite counts as centred.
    """
    left = np.clip(np.nan_to_num(np.asarray(left_stick, dtype=float), nan=0.0, posinf=0.0, neginf=0.0), -1, 1)
    right = np.clip(np.nan_to_num(np.asarray(right_stick, dtype=float), nan=0.0, posinf=0.0, neginf=0.0), -1, 1)
    return np.array([left[1], -left[0], -right[0]]) * np.asarray(TRAINED_COMMAND_LIMITS)


class RemoteCommand(LeafSystem):
    """The command of the remote's sticks (command_from_sticks); zero without a valid remote message.

    .. pydrake_system::
        name: RemoteCommand
        input_ports:
        - remote_message    # ReceivedMessage of rc_command
        output_ports:
        - command           # [vx m/s, vy m/s, wz rad/s]
    """

    def __init__(self):
        super().__init__()
        self._remote_message = self.DeclareAbstractInputPort(
            "remote_message", AbstractValue.Make(ReceivedMessage(None))
        )
        self._command = self.DeclareVectorOutputPort("command", 3, self._calc)

    def get_remote_message_input_port(self) -> InputPort:
        return self._remote_message

    def get_command_output_port(self) -> OutputPort:
        return self._command

    def _calc(self, context: Context, output: BasicVector) -> None:
        message = self._remote_message.Eval(context).message
        command = np.zeros(3) if message is None else command_from_sticks(message.left_stick, message.right_stick)
        output.SetFromVector(command)


class PdTargetsEncoder(LeafSystem):
    """The bridge's pd_tau_targets_lcmt from the supervisor's motor command (qd_des = 0, tau_ff = 0).

    .. pydrake_system::
        name: PdTargetsEncoder
        input_ports:
        - motor_command     # [q_des rad, kp, kd] x 12, joint order
        output_ports:
        - targets_message   # pd_tau_targets_lcmt, Unitree's motor order; timestamp_us the Diagram's time
    """

    def __init__(self):
        super().__init__()
        self._motor_command = self.DeclareVectorInputPort("motor_command", MOTOR_COMMAND_SIZE)
        self._targets = self.DeclareAbstractOutputPort(
            "targets_message", lambda: AbstractValue.Make(pd_tau_targets_lcmt()), self._calc
        )

    def get_motor_command_input_port(self) -> InputPort:
        return self._motor_command

    def get_targets_message_output_port(self) -> OutputPort:
        return self._targets

    def _calc(self, context: Context, output: AbstractValue) -> None:
        n = constants.NUM_JOINTS
        command = self._motor_command.Eval(context)
        time_us = int(round(context.get_time() * 1e6))
        message = pd_targets_message(command[:n], command[n : 2 * n], command[2 * n :], time_us, time_us // 20000)
        output.set_value(message)


class _WakeUp(LeafSystem):
    """A no-op event at WAKE_OFFSET: the Simulator reads LCM after each event, so this one takes in the
    messages that arrived since the last targets went out, just before the tick reads them."""

    def __init__(self, period: float, offset: float):
        super().__init__()
        self.DeclarePeriodicPublishEvent(period_sec=period, offset_sec=offset, publish=lambda context: None)


@dataclass
class DeployDiagram:
    """The built controller Diagram and its handles."""

    diagram: Diagram
    lcm: DrakeLcm
    clock: ReceiptClock
    supervisor: SafetySupervisor
    controller: PolicyController
    observation: BridgeObservation
    decoder: MeasuredStateDecoder
    subscribers: dict[str, LcmSubscriberSystem]
    publisher: LcmPublisherSystem
    operator_request_port: int
    """Index of the Diagram's operator_request input [a Request value, its sequence number] (Deployment.request)."""
    operator_command_port: int | None
    """Index of the Diagram's operator_command input [vx, vy, wz] (None when the remote's sticks give it)."""


def build_deploy_diagram(
    lcm: DrakeLcm, policy: torch.nn.Module | str, config: SafetyConfig | None = None, name_prefix: str = ""
) -> DeployDiagram:
    """The controller Diagram for `policy` on `lcm`; PolicyNotDeployable (before anything is built) for a teacher."""
    module = deployable_policy(policy)
    config = config if config is not None else SafetyConfig()
    builder = DiagramBuilder()
    clock = ReceiptClock()

    def add(name: str, system):
        return builder.AddNamedSystem(f"{name_prefix}{name}", system)

    interface = add("lcm_interface", LcmInterfaceSystem(lcm))
    subscribers = {
        channel: add(
            f"subscribe_{channel}", LcmSubscriberSystem(channel, CheckedMessageSerializer(channel, clock), interface)
        )
        for channel in (STATE_CHANNEL, LEG_CHANNEL, REMOTE_CHANNEL)
    }
    decoder = add("measured_state_decoder", MeasuredStateDecoder())
    observation = add("bridge_observation", BridgeObservation())
    supervisor = add("safety_supervisor", SafetySupervisor(config, CONTROL_PERIOD, TICK_OFFSET))
    controller = add_policy_controller(
        builder, module, observation.get_observation_output_port(), TICK_OFFSET, name_prefix=name_prefix
    )
    # A non-finite network output must reach the supervisor as a NaN q* (it damps), not raise out of the
    # Simulator and leave the bridge holding the last targets.
    for network in (controller.encoder, controller.actor, controller.residual):
        if network is not None:
            network.pass_non_finite_outputs()
    encoder = add("pd_targets_encoder", PdTargetsEncoder())
    publisher = add(
        f"publish_{TARGETS_CHANNEL}",
        LcmPublisherSystem.Make(
            TARGETS_CHANNEL,
            pd_tau_targets_lcmt,
            interface,
            publish_period=CONTROL_PERIOD,
            publish_offset=PUBLISH_OFFSET,
        ),
    )
    add("wake_up", _WakeUp(CONTROL_PERIOD, WAKE_OFFSET))

    state_port = subscribers[STATE_CHANNEL].get_output_port()
    leg_port = subscribers[LEG_CHANNEL].get_output_port()
    remote_port = subscribers[REMOTE_CHANNEL].get_output_port()
    builder.Connect(state_port, decoder.get_state_message_input_port())
    builder.Connect(leg_port, decoder.get_leg_message_input_port())
    builder.Connect(state_port, supervisor.get_state_message_input_port())
    builder.Connect(leg_port, supervisor.get_leg_message_input_port())
    builder.Connect(remote_port, supervisor.get_remote_message_input_port())
    builder.Connect(decoder.get_measured_state_output_port(), supervisor.get_measured_state_input_port())
    builder.Connect(decoder.get_measured_state_output_port(), observation.get_measured_state_input_port())
    builder.Connect(controller.get_joint_target_output_port(), supervisor.get_policy_joint_target_input_port())
    builder.Connect(controller.get_action_output_port(), supervisor.get_policy_action_input_port())
    builder.Connect(supervisor.get_command_output_port(), observation.get_command_input_port())
    builder.Connect(supervisor.get_last_action_output_port(), observation.get_last_action_input_port())
    builder.Connect(supervisor.get_motor_command_output_port(), encoder.get_motor_command_input_port())
    builder.Connect(encoder.get_targets_message_output_port(), publisher.get_input_port())
    operator_command_port = None
    if config.use_remote:
        remote = add("remote_command", RemoteCommand())
        builder.Connect(remote_port, remote.get_remote_message_input_port())
        builder.Connect(remote.get_command_output_port(), supervisor.get_requested_command_input_port())
    else:
        operator_command_port = builder.ExportInput(supervisor.get_requested_command_input_port(), "operator_command")
    operator_request_port = builder.ExportInput(supervisor.get_operator_request_input_port(), "operator_request")
    builder.ExportOutput(supervisor.get_mode_output_port(), "mode")
    builder.ExportOutput(supervisor.get_motor_command_output_port(), "motor_command")
    diagram = builder.Build()
    diagram.set_name(f"{name_prefix}go1_deploy_controller")
    return DeployDiagram(
        diagram=diagram,
        lcm=lcm,
        clock=clock,
        supervisor=supervisor,
        controller=controller,
        observation=observation,
        decoder=decoder,
        subscribers=subscribers,
        publisher=publisher,
        operator_request_port=int(operator_request_port),
        operator_command_port=None if operator_command_port is None else int(operator_command_port),
    )


class Deployment:
    """A Simulator of a DeployDiagram, with the operator's inputs: requests and (without the remote) the command."""

    def __init__(self, deploy: DeployDiagram, realtime_rate: float = 0.0):
        self.deploy = deploy
        self.simulator = Simulator(deploy.diagram)
        self.simulator.set_target_realtime_rate(realtime_rate)
        self.context = self.simulator.get_mutable_context()
        deploy.clock.bind(self.context)
        self._request_count = 0
        self.deploy.diagram.get_input_port(deploy.operator_request_port).FixValue(self.context, [0.0, 0.0])
        if deploy.operator_command_port is not None:
            self.set_command((0.0, 0.0, 0.0))
        self._initialized = False

    def request(self, request: Request) -> None:
        """An operator's request, an event: it acts once, at the next tick, even when it is the last one again (of
        two before a tick, the later); STOP damps until the next request."""
        self._request_count += 1
        self.deploy.diagram.get_input_port(self.deploy.operator_request_port).FixValue(
            self.context, np.array([float(request), float(self._request_count)])
        )

    def set_command(self, command: Sequence[float]) -> None:
        """The operator's (vx m/s, vy m/s, wz rad/s); clipped to the trained range."""
        if self.deploy.operator_command_port is None:
            raise RuntimeError("the remote's sticks give this controller its command (SafetyConfig.use_remote)")
        limits = np.asarray(TRAINED_COMMAND_LIMITS)
        value = np.clip(np.nan_to_num(np.asarray(command, dtype=float)), -limits, limits)
        self.deploy.diagram.get_input_port(self.deploy.operator_command_port).FixValue(self.context, value)

    @property
    def time(self) -> float:
        return self.context.get_time()

    def advance_to(self, time: float) -> None:
        if not self._initialized:
            self.simulator.Initialize()
            self._initialized = True
        self.simulator.AdvanceTo(time)

    def supervisor_context(self) -> Context:
        return self.deploy.supervisor.GetMyContextFromRoot(self.context)

    def damping_targets_message(self) -> pd_tau_targets_lcmt:
        """DAMPING's targets (Kp 0, the damping Kd, q_des the last measured joint positions), made from the Context
        without the Simulator: what to send directly on the LCM when the Simulator cannot go on. With Kp 0 q_des
        adds no torque, so the default pose stands in when the measured pose cannot be read."""
        n = constants.NUM_JOINTS
        try:
            decoder = self.deploy.decoder
            vector = decoder.get_measured_state_output_port().Eval(decoder.GetMyContextFromRoot(self.context))
            q = np.nan_to_num(decode_measured_state(vector).joint_positions)
        except Exception:  # noqa: BLE001 - the Context may be what stopped the Simulator; damping must still go out
            q = constants.DEFAULT_JOINT_ANGLES.copy()
        time_us = int(round(self.time * 1e6))
        kd = np.full(n, self.deploy.supervisor.config.damping_kd)
        return pd_targets_message(q, np.zeros(n), kd, time_us, time_us // 20000)

    @property
    def mode(self) -> Mode:
        return self.deploy.supervisor.supervisor_state(self.supervisor_context()).mode

    @property
    def transitions(self) -> tuple[tuple[float, Mode, str], ...]:
        return self.deploy.supervisor.supervisor_state(self.supervisor_context()).transitions


LOCKSTEP_STEP = 0.25 * PLANT_STEP
"""s; the grid on which run_in_lockstep alternates its Simulators: every event of the controller and of the
simulated robot falls on it, so each sees the other's messages at the times it would in one Diagram."""


def run_in_lockstep(runs: Sequence, end_time: float, realtime: bool = False, grid: float = LOCKSTEP_STEP) -> None:
    """Advances several runs (each with ``time`` and ``advance_to``) sharing one in-process LCM to `end_time`, in
    turn on a grid, in their order: the robot before the controller, so that each reads what the other sent.

    With `realtime`, it waits for the wall clock at each grid point (a desk dry run of both in one process).
    """
    start_time = min(run.time for run in runs)
    wall_start = time_module.perf_counter()
    k = int(np.floor(start_time / grid + 1e-9))
    while True:
        k += 1
        t = min(k * grid, end_time)
        if realtime:
            delay = (t - start_time) - (time_module.perf_counter() - wall_start)
            if delay > 0.0:
                time_module.sleep(delay)
        for run in runs:
            if run.time < t:
                run.advance_to(t)
        if t >= end_time:
            return
