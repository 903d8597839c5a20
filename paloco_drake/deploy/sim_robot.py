"""A simulated Go1 behind the LCM bridge's messages: ``python -m paloco_drake.deploy.sim_robot``.

The plant is the evaluation's (``paloco_drake.scene``: the discrete 200 Hz MultibodyPlant, SAP point contact),
with the scenario's terrain, pushes and initial state (``paloco_drake.scenarios``). In place of the evaluation's
PD it runs the bridge's motor law at every plant step, tau = clip(kp (q_des - q) + kd (qd_des - qd) + tau_ff,
+-tau_max), with each motor's q_des, qd_des, tau_ff, kp and kd from the newest pd_plustau_targets message; until
the first one it holds the measured pose at Kp 20, Kd 0.5, as the bridge does. It publishes, as the bridge fills
them, state_estimator_data (IMU quaternion, rpy, gyroscope, accelerometer, foot forces) and leg_control_data
(motor angles, rates, torques), and an idle rc_command, a quarter plant step after each step is computed
(``paloco_drake.deploy.controller``'s timing).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    DiscreteValues,
    InputPort,
    LeafSystem,
    OutputPort,
)
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import ConstantValueSource, LogVectorOutput, VectorLogSink

from paloco_drake.deploy.lcmtypes import leg_control_data_lcmt, rc_command_lcmt, state_estimator_lcmt
from paloco_drake.deploy.messages import (
    LEG_CHANNEL,
    REMOTE_CHANNEL,
    STATE_CHANNEL,
    TARGETS_CHANNEL,
    CheckedMessageSerializer,
    ReceiptClock,
    ReceivedMessage,
    joints_from_motors,
    motors_from_joints,
)
from paloco_drake.evaluation import initial_go1_state
from paloco_drake.go1_state import Go1StateIndexing, decode_state
from paloco_drake.models.go1 import constants
from paloco_drake.rotations import express_in_body
from paloco_drake.scenarios import Scenario
from paloco_drake.scene import Go1Scene, PlantConfig, add_go1_scene, encode_state, set_joint_damping
from paloco_drake.systems import FootContactSensor, ForceDisturbance

GRAVITY_W = np.array([0.0, 0.0, -constants.STANDARD_GRAVITY])
"""m/s^2; what an accelerometer at rest reads the opposite of."""
STATE_PUBLISH_OFFSET = 0.25 * constants.SIMULATION_TIME_STEP
"""s; a step's state goes out a quarter step after the step (module docstring)."""


def bridge_motor_torque(
    q_desired: np.ndarray,
    qd_desired: np.ndarray,
    tau_feedforward: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    joint_positions: np.ndarray,
    joint_velocities: np.ndarray,
    torque_limits: np.ndarray = constants.TORQUE_LIMITS,
) -> np.ndarray:
    """N m: the bridge's motor law, clipped to the torque limits; with qd* = 0, tau_ff = 0 and the training gains
    it is ``paloco_drake.action.pd_torque`` (tests/test_deploy_sim_robot.py holds them equal)."""
    torque = kp * (q_desired - joint_positions) + kd * (qd_desired - joint_velocities) + tau_feedforward
    return np.clip(torque, -torque_limits, torque_limits)


class BridgeMotorDrive(LeafSystem):
    """The bridge's 200 Hz motor law from the newest valid targets message (module docstring).

    The discrete state holds the command in force ([q_des, qd_des, tau_ff, kp, kd] x 12, joint order): the
    measured pose at Kp 20, Kd 0.5 from initialization, then each valid message's. The torque reads a valid
    message directly (so a message taken in before a plant step acts at that step) and the held command otherwise.

    .. pydrake_system::
        name: BridgeMotorDrive
        input_ports:
        - plant_state       # the Go1's [q, v]
        - targets_message   # ReceivedMessage of pd_plustau_targets
        output_ports:
        - joint_torque      # N m, joint order
    """

    def __init__(self, indexing: Go1StateIndexing):
        super().__init__()
        self._indexing = indexing
        n = constants.NUM_JOINTS
        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._targets = self.DeclareAbstractInputPort("targets_message", AbstractValue.Make(ReceivedMessage(None)))
        self._held = self.DeclareDiscreteState(5 * n)
        self._joint_torque = self.DeclareVectorOutputPort("joint_torque", n, self._calc_torque)
        self.DeclareInitializationDiscreteUpdateEvent(self._hold_measured_pose)
        self.DeclarePeriodicDiscreteUpdateEvent(constants.SIMULATION_TIME_STEP, 0.0, self._hold_newest)

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_targets_message_input_port(self) -> InputPort:
        return self._targets

    def get_joint_torque_output_port(self) -> OutputPort:
        return self._joint_torque

    def _message_command(self, context: Context) -> np.ndarray | None:
        message = self._targets.Eval(context).message
        if message is None:
            return None
        fields = (message.q_des, message.qd_des, message.tau_ff, message.kp, message.kd)
        command = np.concatenate([joints_from_motors(values) for values in fields])
        return command if np.all(np.isfinite(command)) else None

    def _command(self, context: Context) -> np.ndarray:
        command = self._message_command(context)
        return command if command is not None else context.get_discrete_state(self._held).get_value()

    def _hold_measured_pose(self, context: Context, discrete_state: DiscreteValues) -> None:
        n = constants.NUM_JOINTS
        q = decode_state(self._plant_state.Eval(context), self._indexing).joint_positions
        held = np.concatenate([q, np.zeros(n), np.zeros(n), np.full(n, constants.KP), np.full(n, constants.KD)])
        discrete_state.get_mutable_vector(self._held).SetFromVector(held)

    def _hold_newest(self, context: Context, discrete_state: DiscreteValues) -> None:
        discrete_state.get_mutable_vector(self._held).SetFromVector(self._command(context))

    def _calc_torque(self, context: Context, output: BasicVector) -> None:
        n = constants.NUM_JOINTS
        command = self._command(context).reshape(5, n)
        state = decode_state(self._plant_state.Eval(context), self._indexing)
        output.SetFromVector(bridge_motor_torque(*command, state.joint_positions, state.joint_velocities))


def state_estimator_message(
    quaternion_WB: np.ndarray, w_WB_W: np.ndarray, a_WB_W: np.ndarray, foot_forces: np.ndarray, time_us: int
) -> state_estimator_lcmt:
    """The bridge's state_estimator_lcmt of a trunk state: the fields it fills, the rest zero."""
    quaternion = np.asarray(quaternion_WB, dtype=float) / np.linalg.norm(quaternion_WB)
    message = state_estimator_lcmt()
    message.quat = quaternion.tolist()
    message.rpy = RollPitchYaw(Quaternion(quaternion)).vector().tolist()
    w_WB_B, specific_force_B = express_in_body(quaternion, np.stack([w_WB_W, np.asarray(a_WB_W) - GRAVITY_W]))
    message.omegaBody = w_WB_B.tolist()
    message.aBody = specific_force_B.tolist()
    message.contact_estimate = np.asarray(foot_forces, dtype=float).tolist()
    message.timestamp_us = int(time_us)
    return message


class BridgeStateEncoder(LeafSystem):
    """The state_estimator_data and leg_control_data messages of the simulated Go1.

    .. pydrake_system::
        name: BridgeStateEncoder
        input_ports:
        - plant_state              # the Go1's [q, v]
        - generalized_acceleration # the Go1's vdot (the trunk's [alpha_WB_W, a_WB_W] first)
        - foot_force               # N, |F| per foot, leg order (the bridge's raw foot force readings)
        - joint_torque             # N m, joint order (the drive's, reported as tau_est)
        output_ports:
        - state_message            # state_estimator_lcmt
        - leg_message              # leg_control_data_lcmt, Unitree's motor order
    """

    def __init__(self, indexing: Go1StateIndexing):
        super().__init__()
        self._indexing = indexing
        n = constants.NUM_JOINTS
        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._acceleration = self.DeclareVectorInputPort("generalized_acceleration", indexing.num_velocities)
        self._foot_force = self.DeclareVectorInputPort("foot_force", constants.NUM_LEGS)
        self._joint_torque = self.DeclareVectorInputPort("joint_torque", n)
        self._state_message = self.DeclareAbstractOutputPort(
            "state_message", lambda: AbstractValue.Make(state_estimator_lcmt()), self._calc_state
        )
        self._leg_message = self.DeclareAbstractOutputPort(
            "leg_message", lambda: AbstractValue.Make(leg_control_data_lcmt()), self._calc_leg
        )

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_generalized_acceleration_input_port(self) -> InputPort:
        return self._acceleration

    def get_foot_force_input_port(self) -> InputPort:
        return self._foot_force

    def get_joint_torque_input_port(self) -> InputPort:
        return self._joint_torque

    def get_state_message_output_port(self) -> OutputPort:
        return self._state_message

    def get_leg_message_output_port(self) -> OutputPort:
        return self._leg_message

    def _calc_state(self, context: Context, output: AbstractValue) -> None:
        state = decode_state(self._plant_state.Eval(context), self._indexing)
        vdot = self._acceleration.Eval(context)
        a_WB_W = vdot[self._indexing.linear_velocity - self._indexing.num_positions]
        time_us = int(round(context.get_time() * 1e6))
        output.set_value(
            state_estimator_message(state.quaternion_WB, state.w_WB_W, a_WB_W, self._foot_force.Eval(context), time_us)
        )

    def _calc_leg(self, context: Context, output: AbstractValue) -> None:
        state = decode_state(self._plant_state.Eval(context), self._indexing)
        message = leg_control_data_lcmt()
        message.q = motors_from_joints(state.joint_positions).tolist()
        message.qd = motors_from_joints(state.joint_velocities).tolist()
        message.tau_est = motors_from_joints(self._joint_torque.Eval(context)).tolist()
        message.timestamp_us = int(round(context.get_time() * 1e6))
        output.set_value(message)


@dataclass
class SimRobotDiagram:
    diagram: Diagram
    scene: Go1Scene
    clock: ReceiptClock
    drive: BridgeMotorDrive
    state_log: VectorLogSink
    """The Go1's [q, v] at every plant step (ground truth the bridge does not send)."""
    torque_log: VectorLogSink


def build_sim_robot_diagram(lcm: DrakeLcm, scenario: Scenario, name_prefix: str = "") -> SimRobotDiagram:
    """The simulated Go1 on `lcm`, with `scenario`'s terrain and pushes (its command schedule is not used:
    the controller's operator or remote gives the commands)."""
    builder = DiagramBuilder()
    clock = ReceiptClock()
    scene = add_go1_scene(builder, PlantConfig(), scenario.terrain)
    plant, period = scene.plant, scene.plant.time_step()

    def add(name: str, system):
        return builder.AddNamedSystem(f"{name_prefix}{name}", system)

    interface = add("lcm_interface", LcmInterfaceSystem(lcm))
    targets = add(
        f"subscribe_{TARGETS_CHANNEL}",
        LcmSubscriberSystem(TARGETS_CHANNEL, CheckedMessageSerializer(TARGETS_CHANNEL, clock), interface),
    )
    drive = add("bridge_motor_drive", BridgeMotorDrive(scene.indexing))
    encoder = add("bridge_state_encoder", BridgeStateEncoder(scene.indexing))
    feet = add("foot_contact_sensor", FootContactSensor(scene.foot_geometry_ids))
    state_port = scene.get_go1_state_output_port()
    builder.Connect(state_port, drive.get_plant_state_input_port())
    builder.Connect(targets.get_output_port(), drive.get_targets_message_input_port())
    builder.Connect(drive.get_joint_torque_output_port(), scene.get_actuation_input_port())
    builder.Connect(state_port, encoder.get_plant_state_input_port())
    builder.Connect(
        plant.get_generalized_acceleration_output_port(scene.model_instance),
        encoder.get_generalized_acceleration_input_port(),
    )
    builder.Connect(plant.get_contact_results_output_port(), feet.get_contact_results_input_port())
    builder.Connect(feet.get_foot_force_output_port(), encoder.get_foot_force_input_port())
    builder.Connect(drive.get_joint_torque_output_port(), encoder.get_joint_torque_input_port())
    if scenario.all_force_windows:
        disturbance = add(
            "force_disturbance",
            ForceDisturbance(scene.trunk.index(), scene.p_BoBcm_B, scene.indexing, windows=scenario.all_force_windows),
        )
        builder.Connect(state_port, disturbance.get_plant_state_input_port())
        builder.Connect(disturbance.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())
    remote = add("idle_remote", ConstantValueSource(AbstractValue.Make(rc_command_lcmt())))
    for channel, kind, port in (
        (STATE_CHANNEL, state_estimator_lcmt, encoder.get_state_message_output_port()),
        (LEG_CHANNEL, leg_control_data_lcmt, encoder.get_leg_message_output_port()),
        (REMOTE_CHANNEL, rc_command_lcmt, remote.get_output_port()),
    ):
        publisher = add(
            f"publish_{channel}",
            LcmPublisherSystem.Make(
                channel, kind, interface, publish_period=period, publish_offset=STATE_PUBLISH_OFFSET
            ),
        )
        builder.Connect(port, publisher.get_input_port())
    state_log = LogVectorOutput(state_port, builder, period)
    torque_log = LogVectorOutput(drive.get_joint_torque_output_port(), builder, period)
    diagram = builder.Build()
    diagram.set_name(f"{name_prefix}go1_sim_robot")
    return SimRobotDiagram(diagram, scene, clock, drive, state_log, torque_log)


class SimRobot:
    """A Simulator of the simulated Go1, started in the scenario's initial state (standing, as the evaluation)."""

    def __init__(self, sim: SimRobotDiagram, scenario: Scenario, realtime_rate: float = 0.0):
        self.sim, self.scenario = sim, scenario
        self.simulator = Simulator(sim.diagram)
        self.simulator.set_target_realtime_rate(realtime_rate)
        self.context = self.simulator.get_mutable_context()
        sim.clock.bind(self.context)
        scene = sim.scene
        plant_context = scene.plant.GetMyMutableContextFromRoot(self.context)
        x0 = encode_state(initial_go1_state(scenario), scene.indexing)
        scene.plant.SetPositionsAndVelocities(plant_context, scene.model_instance, x0)
        set_joint_damping(scene.plant, plant_context, scene.model_instance, scenario.joint_damping)
        self._initialized = False

    @property
    def time(self) -> float:
        return self.context.get_time()

    def advance_to(self, time: float) -> None:
        if not self._initialized:
            self.simulator.Initialize()
            self._initialized = True
        self.simulator.AdvanceTo(time)

    def logged_states(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (T,), Go1 states (T, 37)) logged at every plant step."""
        log = self.sim.state_log.FindLog(self.context)
        return log.sample_times(), log.data().T


def main(argv: list[str] | None = None) -> int:
    from paloco_drake.cli import OneLineErrorParser, finite_float
    from paloco_drake.scenarios import make_scenario

    parser = OneLineErrorParser(
        prog="python -m paloco_drake.deploy.sim_robot",
        description="A simulated Go1 behind the LCM bridge's messages, at real time.",
    )
    parser.add_argument("--lcm-url", default="memq://", help="LCM URL (default memq://: this process only)")
    parser.add_argument(
        "--scenario",
        default="stand",
        choices=("stand", "walk", "kick", "random_pushes"),
        help="the terrain, pushes and start of this scenario (its commands are the controller's)",
    )
    parser.add_argument("--duration", type=finite_float, default=10.0, help="s of simulated time (default 10)")
    arguments = parser.parse_args(argv)
    if not arguments.duration > 0.0:
        parser.error(f"--duration must be positive, got {arguments.duration:g}")
    scenario = make_scenario(arguments.scenario, arguments.duration)
    lcm = DrakeLcm(arguments.lcm_url)
    robot = SimRobot(build_sim_robot_diagram(lcm, scenario), scenario, realtime_rate=1.0)
    print(f"sim_robot: Go1 on {arguments.lcm_url}, scenario {scenario.name}, {arguments.duration:g} s", flush=True)
    robot.advance_to(arguments.duration)
    times, states = robot.logged_states()
    p_WB = states[-1, robot.sim.scene.indexing.position]
    print(f"sim_robot: done at t = {times[-1]:.2f} s, trunk at ({p_WB[0]:.2f}, {p_WB[1]:.2f}, {p_WB[2]:.2f}) m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
