"""The deploy controller over LCM's in-process provider: the safety triggers on a scripted bridge, bad input, and
the full chain with the simulated Go1 (memq:// only, never a network address)."""

import subprocess
import sys

import lcm
import numpy as np
import pydrake.lcm
import pytest
import torch
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from paloco_drake.action import pd_torque
from paloco_drake.controller import add_policy_controller
from paloco_drake.deploy.__main__ import main as deploy_main
from paloco_drake.deploy.bench import (
    SAFETY_TRIGGERS,
    ScriptedBridge,
    damping_latency,
    evaluation_speed_and_fall,
    lcm_speed_and_fall,
    non_finite_policy_latency,
    operator_stop_latency,
    policy_overflowing_when_walking,
    run_over_lcm,
    standing_messages,
)
from paloco_drake.deploy.controller import (
    CONTROL_PERIOD,
    Deployment,
    PolicyNotDeployable,
    build_deploy_diagram,
    run_in_lockstep,
)
from paloco_drake.deploy.lcmtypes import leg_control_data_lcmt, pd_tau_targets_lcmt
from paloco_drake.deploy.message_log import MessageLog
from paloco_drake.deploy.messages import LEG_CHANNEL, MESSAGE_TYPES, STATE_CHANNEL, TARGETS_CHANNEL
from paloco_drake.deploy.safety import Mode, Request, SafetyConfig
from paloco_drake.deploy.sim_robot import SimRobot, bridge_motor_torque, build_sim_robot_diagram
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SIZE
from paloco_drake.policies import PolicyLoadError, load_policy, save_policy
from paloco_drake.scenarios import kick, stand, walk
from paloco_drake.systems.network import NetworkSystem


@pytest.mark.parametrize("trigger", list(SAFETY_TRIGGERS))
def test_each_safety_trigger_damps_within_one_control_period(trigger):
    latency, deployment, bridge = damping_latency(trigger)
    modes = [mode for _, mode, _ in deployment.transitions]
    assert Mode.STANDING in modes, deployment.transitions  # it stood before the broken input
    assert deployment.mode == Mode.DAMPING
    assert 0.0 <= latency <= CONTROL_PERIOD, (trigger, latency)
    # Damping is Kp 0 and the damping Kd on every motor, and every later message damps too.
    damped_at = bridge.first_damping_after(0.2)
    late = [message for time, message in bridge.targets if time >= damped_at]
    assert late and all(not any(message.kp) for message in late)
    assert all(np.allclose(message.kd, SafetyConfig().damping_kd) for message in late)


def test_operator_stop_damps_within_one_control_period():
    latency, deployment = operator_stop_latency()
    assert deployment.mode == Mode.DAMPING and 0.0 <= latency <= CONTROL_PERIOD


def test_stale_state_is_judged_on_the_diagram_clock():
    # The scripted bridge stops at 0.30 s; the simulated clock (no sleep) runs on: damping exactly when the last
    # message is older than the timeout, not before.
    lcm_bus = DrakeLcm("memq://")
    config = SafetyConfig(stand_up_duration=0.1)
    deployment = Deployment(build_deploy_diagram(lcm_bus, "paloco", config))
    bridge = ScriptedBridge(lcm_bus)
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.30, lambda time: standing_messages())
    last_message_time = max(t for t in np.arange(0, 0.30, 0.005) + 0.00125 if t < 0.30)
    bridge.run(deployment, last_message_time + config.state_timeout - 0.001, lambda time: {})
    assert deployment.mode == Mode.STANDING
    assert all(any(message.kp) for _, message in bridge.targets if _ > 0.2)
    bridge.run(deployment, 0.5, lambda time: {})
    assert deployment.mode == Mode.DAMPING and "stale state_estimator_data" in deployment.transitions[-1][2]
    assert (
        bridge.first_damping_after(last_message_time + config.state_timeout)
        - (last_message_time + config.state_timeout)
        <= CONTROL_PERIOD
    )


def test_a_stale_remote_alone_is_judged_on_the_diagram_clock():
    # State and leg messages go on; only rc_command stops at 0.30 s: damping when its last message is older than
    # remote_timeout (not state_timeout, and not before), for a controller that takes its commands from the remote.
    lcm_bus = DrakeLcm("memq://")
    config = SafetyConfig(stand_up_duration=0.1, use_remote=True)
    deployment = Deployment(build_deploy_diagram(lcm_bus, "paloco", config))
    bridge = ScriptedBridge(lcm_bus)
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.30, lambda time: standing_messages())
    last_remote_time = max(t for t in np.arange(0, 0.30, 0.005) + 0.00125 if t < 0.30)
    without_remote = SAFETY_TRIGGERS["stale remote"]
    bridge.run(deployment, last_remote_time + config.remote_timeout - 0.001, lambda time: without_remote())
    assert deployment.mode == Mode.STANDING, deployment.transitions
    bridge.run(deployment, last_remote_time + config.remote_timeout + 0.1, lambda time: without_remote())
    assert deployment.mode == Mode.DAMPING and deployment.transitions[-1][2].startswith("stale rc_command")
    timeout_time = last_remote_time + config.remote_timeout
    assert 0.0 <= bridge.first_damping_after(timeout_time) - timeout_time <= CONTROL_PERIOD


def test_a_lasting_fault_is_one_transition_not_one_a_tick():
    # A stale stream's age grows at every tick: still one fault, recorded (and printed by the deploy command) once.
    lcm_bus = DrakeLcm("memq://")
    deployment = Deployment(build_deploy_diagram(lcm_bus, "paloco", SafetyConfig(stand_up_duration=0.1)))
    bridge = ScriptedBridge(lcm_bus)
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.3, lambda time: standing_messages())
    bridge.run(deployment, 1.3, lambda time: {})
    stale = [reason for _, _, reason in deployment.transitions if reason.startswith("stale state_estimator_data")]
    assert deployment.mode == Mode.DAMPING and len(stale) == 1, deployment.transitions


def test_a_bad_message_keeps_the_robot_in_damping_after_good_ones_resume():
    lcm_bus = DrakeLcm("memq://")
    deployment = Deployment(build_deploy_diagram(lcm_bus, "paloco", SafetyConfig(stand_up_duration=0.1)))
    bridge = ScriptedBridge(lcm_bus)
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.3, lambda time: standing_messages())
    bad = {**standing_messages(), STATE_CHANNEL: standing_messages()[STATE_CHANNEL][:-1]}
    bridge.run(deployment, 0.31, lambda time: bad)
    bridge.run(deployment, 0.8, lambda time: standing_messages())
    assert deployment.mode == Mode.DAMPING
    assert "bad message on state_estimator_data: 159 bytes" in deployment.transitions[-1][2]
    assert all(not any(message.kp) for time, message in bridge.targets if time > 0.33)
    # A walk request is refused in damping; a stand request, with the messages good again, stands it up.
    deployment.request(Request.WALK)
    bridge.run(deployment, 0.9, lambda time: standing_messages())
    assert deployment.mode == Mode.DAMPING and "refused" in deployment.transitions[-1][2]
    deployment.request(Request.STAND)
    bridge.run(deployment, 1.0, lambda time: standing_messages())
    assert deployment.mode in (Mode.STANDING_UP, Mode.STANDING)


def test_the_same_request_again_acts_again():
    # Requests are events: a second stand after a fault is refused while the fault lasts and stands up once
    # the messages are good again; a second walk while walking changes nothing and is not refused.
    lcm_bus = DrakeLcm("memq://")
    deployment = Deployment(build_deploy_diagram(lcm_bus, "paloco", SafetyConfig(stand_up_duration=0.1)))
    bridge = ScriptedBridge(lcm_bus)
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.3, lambda time: standing_messages())
    assert deployment.mode == Mode.STANDING
    bridge.run(deployment, 0.4, lambda time: {})
    assert deployment.mode == Mode.DAMPING
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.45, lambda time: {})
    assert deployment.mode == Mode.DAMPING
    assert deployment.transitions[-1][2].startswith("STAND refused: stale state_estimator_data"), deployment.transitions
    bridge.run(deployment, 0.6, lambda time: standing_messages())
    assert deployment.mode == Mode.DAMPING  # good messages alone do not stand it up
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.8, lambda time: standing_messages())
    assert [mode for _, mode, _ in deployment.transitions[-2:]] == [Mode.STANDING_UP, Mode.STANDING]
    deployment.request(Request.WALK)
    bridge.run(deployment, 0.9, lambda time: standing_messages())
    deployment.request(Request.WALK)
    bridge.run(deployment, 1.0, lambda time: standing_messages())
    assert deployment.mode == Mode.WALKING and deployment.transitions[-1][1:] == (Mode.WALKING, "walk request")


def test_the_deploy_commands_same_request_twice_acts_twice(tmp_path, capsys):
    arguments = ["--policy", "paloco", "--sim-robot", "--duration", "2.1", "--at", "0", "stand", "--at", "1.9", "stand"]
    assert deploy_main([*arguments, "--log", str(tmp_path / "run.lcmlog")]) == 0
    printed = capsys.readouterr().out
    assert printed.count("STANDING_UP  stand request") == 2, printed


def test_walk_is_refused_until_standing_and_targets_are_clamped():
    lcm_bus = DrakeLcm("memq://")
    deployment = Deployment(build_deploy_diagram(lcm_bus, "paloco", SafetyConfig(stand_up_duration=0.5)))
    bridge = ScriptedBridge(lcm_bus)
    deployment.request(Request.WALK)
    bridge.run(deployment, 0.1, lambda time: standing_messages())
    assert deployment.mode == Mode.DAMPING and "WALK refused" in deployment.transitions[-1][2]
    # Standing up from a crouch: the targets start at the measured pose and move by at most the step limit.
    crouch = constants.DEFAULT_JOINT_ANGLES.copy()
    crouch[2::3] = constants.JOINT_LOWER_LIMITS[2::3] + 0.05
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.7, lambda time: standing_messages(joint_positions=crouch))
    q_des = np.array([message.q_des for time, message in bridge.targets if time > 0.1 and any(message.kp)])
    assert len(q_des) > 10
    np.testing.assert_allclose(q_des[0], crouch, atol=0.1)
    assert np.all(np.abs(np.diff(q_des, axis=0)) <= np.asarray(SafetyConfig().max_target_step) + 1e-9)
    np.testing.assert_allclose(q_des[-1], constants.DEFAULT_JOINT_ANGLES, atol=1e-9)


def test_a_policy_with_a_nan_output_keeps_the_robot_in_damping(tmp_path):
    # One NaN actor bias: q* is NaN from t = 0, in DAMPING already (the policy runs in every mode). A policy file
    # cannot carry it (save_policy and load_policy refuse NaN weights), so the module goes in as it is.
    module = load_policy("mefa")
    with torch.no_grad():
        module.actor[-1].bias[3] = float("nan")
    with pytest.raises(PolicyLoadError, match="NaN"):
        save_policy(module, "student", module.policy_kwargs(), tmp_path / "nan_bias.pt")
    lcm_bus = DrakeLcm("memq://")
    deployment = Deployment(build_deploy_diagram(lcm_bus, module, SafetyConfig(stand_up_duration=0.1)))
    bridge = ScriptedBridge(lcm_bus)
    deployment.request(Request.STAND)
    bridge.run(deployment, 0.3, lambda time: standing_messages())
    reasons = [reason for _, _, reason in deployment.transitions]
    assert deployment.mode == Mode.DAMPING, deployment.transitions
    assert "the policy's q* is not finite" in reasons and "STAND refused: the policy's q* is not finite" in reasons
    # Every period's targets went out, all damping, from the first one on.
    assert len(bridge.targets) == round(0.3 / CONTROL_PERIOD)
    assert bridge.first_damping_after(0.0) == pytest.approx(bridge.targets[0][0])
    assert all(not any(message.kp) for _, message in bridge.targets)
    assert all(np.allclose(message.kd, SafetyConfig().damping_kd) for _, message in bridge.targets)


@pytest.mark.filterwarnings("ignore:(overflow|invalid value) encountered in matmul:RuntimeWarning")
def test_a_policy_output_turning_non_finite_when_walking_damps_within_one_control_period(tmp_path):
    # Finite weights (a file save_policy writes and the controller loads) whose output is NaN at 1 m/s only.
    module = policy_overflowing_when_walking("mefa")
    save_policy(module, "student", module.policy_kwargs(), tmp_path / "overflowing.pt")
    latency, output_time, deployment, bridge = non_finite_policy_latency(str(tmp_path / "overflowing.pt"))
    modes = [mode for _, mode, _ in deployment.transitions]
    assert Mode.STANDING in modes and Mode.WALKING in modes, deployment.transitions
    assert deployment.mode == Mode.DAMPING and deployment.transitions[-1][2] == "the policy's q* is not finite"
    assert 0.0 <= latency <= CONTROL_PERIOD, (output_time, latency)
    # The policy's targets went out while standing and walking finite; none after the non-finite q*.
    assert any(any(message.kp) for time, message in bridge.targets if time < output_time)
    assert all(not any(message.kp) for time, message in bridge.targets if time > output_time)
    assert all(np.all(np.isfinite(message.q_des)) for _, message in bridge.targets)
    # The NaN action is not fed back as o_t's last action: the supervisor's tick (an unrestricted update, which
    # Drake applies before the discrete ones) has left WALKING when the history takes in the next o_t.
    history = deployment.deploy.controller.history
    history_context = history.GetMyContextFromRoot(deployment.context)
    assert np.all(np.isfinite(history.get_history_output_port().Eval(history_context)))


class _InfiniteNetwork:
    """Three outputs, one infinite; `returned` of them come back (fewer: a misshapen output)."""

    input_size, output_size = 2, 3

    def __init__(self, returned: int = 3):
        self.returned = returned

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.array([1.0, np.inf, 2.0])[: self.returned]


def _network_output(system: NetworkSystem) -> np.ndarray:
    context = system.CreateDefaultContext()
    system.input_port("x").FixValue(context, np.zeros(2))
    return system.evaluate(context)


def test_a_network_raises_on_a_non_finite_output_unless_told_to_pass_it_on_as_nan():
    # The evaluation's default (it stops with an error) against the deploy controller's (its supervisor damps).
    with pytest.raises(RuntimeError, match="non-finite"):
        _network_output(NetworkSystem(_InfiniteNetwork(), [("x", 2)], "y"))
    passing = NetworkSystem(_InfiniteNetwork(), [("x", 2)], "y")
    passing.pass_non_finite_outputs()
    assert np.all(np.isnan(_network_output(passing)))  # all NaN: an action clip would make a number of an inf
    misshapen = NetworkSystem(_InfiniteNetwork(returned=2), [("x", 2)], "y")
    misshapen.pass_non_finite_outputs()
    with pytest.raises(RuntimeError, match="misshapen"):
        _network_output(misshapen)


def test_the_evaluations_policy_controller_still_raises_on_a_nan_output():
    module = load_policy("mefa")
    with torch.no_grad():
        module.actor[-1].bias[3] = float("nan")
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.zeros(OBSERVATION_SIZE)))
    controller = add_policy_controller(builder, module, source.get_output_port(), offset=0.0)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    with pytest.raises(RuntimeError, match="student_actor at t = 0.000 s returned a non-finite"):
        controller.actor.get_action_output_port().Eval(controller.actor.GetMyContextFromRoot(context))


@pytest.mark.parametrize(
    ("duration", "where"), [(1.0, "the control loop stopped"), (0.4, "stopping into damping failed")]
)
def test_a_failure_in_the_deploy_loop_sends_damping_targets_directly(tmp_path, monkeypatch, capsys, duration, where):
    # Any exception, in the loop or in the stop after it (through the same Simulator): the robot is left damped
    # by a message sent past the Simulator, and the command ends with one line. The failure is made here (from
    # 0.4 s on, standing up by then); a non-finite policy output no longer raises.
    advance_to = Deployment.advance_to

    def failing_advance_to(self, time):
        advance_to(self, time)
        if self.time > 0.4:
            raise RuntimeError("a failure inside the Simulator\nover two lines")

    monkeypatch.setattr(Deployment, "advance_to", failing_advance_to)
    on_the_bus: list[pd_tau_targets_lcmt] = []

    def listened_lcm(url: str) -> DrakeLcm:
        bus = DrakeLcm(url)
        bus.Subscribe(TARGETS_CHANNEL, lambda data: on_the_bus.append(pd_tau_targets_lcmt.decode(data)))
        buses.append(bus)
        return bus

    buses: list[DrakeLcm] = []
    monkeypatch.setattr(pydrake.lcm, "DrakeLcm", listened_lcm)
    log = tmp_path / "run.lcmlog"
    arguments = ["--policy", "paloco", "--sim-robot", "--duration", str(duration), "--at", "0", "stand"]
    assert deploy_main([*arguments, "--log", str(log)]) == 1
    (bus,) = buses
    bus.HandleSubscriptions(0)
    assert not any(on_the_bus[-1].kp) and any(any(message.kp) for message in on_the_bus)  # what went out last
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and error.startswith(f"error: {where} at t = 0.40")
    assert "over two lines; sent damping targets on pd_plustau_targets directly" in error
    events = [(event.channel, event.data) for event in lcm.EventLog(str(log), "r")]
    targets = [pd_tau_targets_lcmt.decode(data) for channel, data in events if channel == TARGETS_CHANNEL]
    assert any(any(message.kp) for message in targets[:-1])  # standing up through the Simulator until then
    assert not any(targets[-1].kp) and np.allclose(targets[-1].kd, SafetyConfig().damping_kd)
    legs = [leg_control_data_lcmt.decode(data) for channel, data in events if channel == LEG_CHANNEL]
    assert any(np.allclose(targets[-1].q_des, leg.q) for leg in legs[-5:])  # a last measured pose


def test_a_teacher_policy_is_refused_before_anything_runs():
    with pytest.raises(PolicyNotDeployable, match="paloco_teacher.*is a teacher, not deployable"):
        build_deploy_diagram(DrakeLcm("memq://"), "paloco_teacher")
    result = subprocess.run(
        [sys.executable, "-m", "paloco_drake.deploy", "--policy", "paloco_teacher", "--lcm-url", "memq://"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "is a teacher, not deployable" in result.stderr
    assert "Traceback" not in result.stderr


def test_bridge_motor_law_is_the_training_pd_with_zero_feedforward():
    rng = np.random.default_rng(1)
    q_des, q, v = rng.normal(size=(3, 12))
    zero = np.zeros(12)
    np.testing.assert_allclose(
        bridge_motor_torque(q_des, zero, zero, np.full(12, constants.KP), np.full(12, constants.KD), q, 10 * v),
        pd_torque(q_des, q, 10 * v),
    )


def test_full_chain_over_memq_stands_walks_and_logs_every_message(tmp_path):
    lcm_bus = DrakeLcm("memq://")
    scenario = stand(3.0)
    robot = SimRobot(build_sim_robot_diagram(lcm_bus, scenario), scenario)
    deployment = Deployment(build_deploy_diagram(lcm_bus, "paloco", SafetyConfig(stand_up_duration=0.5)))
    message_log = MessageLog(lcm_bus, tmp_path / "run.lcmlog", clock=lambda: deployment.time)
    deployment.request(Request.STAND)
    run_in_lockstep([robot, deployment], 0.7)
    assert deployment.mode == Mode.STANDING
    deployment.request(Request.WALK)
    deployment.set_command((0.5, 0.0, 0.0))
    run_in_lockstep([robot, deployment], 2.5)
    message_log.close()
    assert deployment.mode == Mode.WALKING, deployment.transitions
    times, states = robot.logged_states()
    indexing = robot.sim.scene.indexing
    assert states[-1, indexing.position[0]] > 0.3  # it walked forward
    assert states[:, indexing.position[2]].min() > 0.2
    # The log reads back: every event decodes as its channel's type, in and out, at the rates they were sent.
    counts = dict.fromkeys(MESSAGE_TYPES, 0)
    for event in lcm.EventLog(str(tmp_path / "run.lcmlog"), "r"):
        MESSAGE_TYPES[event.channel].decode(event.data)
        counts[event.channel] += 1
    assert counts[STATE_CHANNEL] >= 0.99 * 2.5 / constants.SIMULATION_TIME_STEP
    assert abs(counts[TARGETS_CHANNEL] - 2.5 / CONTROL_PERIOD) <= 1


@pytest.mark.slow
def test_walk_over_lcm_matches_the_in_process_evaluation():
    scenario = walk(10.0)
    run = run_over_lcm(scenario)
    speed, fell = lcm_speed_and_fall(run, scenario)
    reference_speed, reference_fell = evaluation_speed_and_fall(scenario)
    assert not fell and not reference_fell
    assert abs(speed - reference_speed) <= 0.15, (speed, reference_speed)
    assert run.deployment.mode == Mode.WALKING


@pytest.mark.slow
def test_kick_over_lcm_is_survived():
    scenario = kick(8.0)
    run = run_over_lcm(scenario)
    _, fell = lcm_speed_and_fall(run, scenario)
    assert not fell
    assert run.deployment.mode == Mode.WALKING, run.deployment.transitions
