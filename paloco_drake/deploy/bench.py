"""``python -m paloco_drake.deploy.bench``: the deploy controller's figures, over LCM's in-process provider.

- the walk (10 s, 1 m/s from its second second) and the 16.6 N s kick with the simulated Go1 over LCM, beside the
  in-process Drake evaluation of the same scenarios: mean forward speed over [3 s, 10 s] of the walk, falls;
- per safety trigger, from a scripted bridge, the time from the broken input to the first damping targets (and
  from a policy tick whose q* is not finite, with a policy made to overflow when it walks);
- the controller's compute per 50 Hz tick (mean, worst), timed around its Simulator alone in the lockstep walk.
"""

from __future__ import annotations

import argparse
import json
import time as time_module
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from pydrake.lcm import DrakeLcm

from paloco_drake.deploy.controller import (
    CONTROL_PERIOD,
    LOCKSTEP_STEP,
    PLANT_STEP,
    TICK_OFFSET,
    Deployment,
    build_deploy_diagram,
    run_in_lockstep,
)
from paloco_drake.deploy.lcmtypes import (
    leg_control_data_lcmt,
    pd_tau_targets_lcmt,
    rc_command_lcmt,
    state_estimator_lcmt,
)
from paloco_drake.deploy.messages import (
    LEG_CHANNEL,
    REMOTE_CHANNEL,
    STATE_CHANNEL,
    TARGETS_CHANNEL,
    motors_from_joints,
)
from paloco_drake.deploy.safety import Mode, Request, SafetyConfig
from paloco_drake.deploy.sim_robot import SimRobot, build_sim_robot_diagram
from paloco_drake.evaluation import has_fallen
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SLICES
from paloco_drake.policies import load_policy
from paloco_drake.policy.student import ResidualPolicy
from paloco_drake.rotations import express_in_body
from paloco_drake.scenarios import Scenario, kick, walk

STAND_REQUEST_TIME = 0.0
"""s; the operator asks to stand at once, and to walk WALK_DELAY after standing up."""
WALK_DELAY = 0.5


@dataclass
class ScriptedBridge:
    """A stand-in for the robot's bridge in tests: publishes the messages `messages(t)` gives, every plant step
    (a quarter step after it, as the simulated robot), and records the targets the controller sends."""

    lcm: DrakeLcm
    targets: list[tuple[float, pd_tau_targets_lcmt]] = field(default_factory=list)
    """(the controller's time at sending, s; the message)."""

    def __post_init__(self) -> None:
        self.lcm.Subscribe(TARGETS_CHANNEL, self._on_targets)

    def _on_targets(self, data: bytes) -> None:
        message = pd_tau_targets_lcmt.decode(data)
        self.targets.append((message.timestamp_us * 1e-6, message))

    def run(self, deployment: Deployment, end_time: float, messages: Callable[[float], dict[str, bytes]]) -> None:
        """Advances `deployment` to `end_time`, publishing at each plant step what `messages(t)` returns."""
        while deployment.time < end_time - 1e-9:
            k = int(np.floor(deployment.time / PLANT_STEP + 1e-9))
            publish_time = k * PLANT_STEP + 0.25 * PLANT_STEP
            if publish_time < deployment.time - 1e-9:
                publish_time += PLANT_STEP
            deployment.advance_to(min(publish_time, end_time))
            if deployment.time >= end_time - 1e-9:
                return
            for channel, data in messages(deployment.time).items():
                self.lcm.Publish(channel, data)
            deployment.advance_to(min(publish_time + 0.5 * PLANT_STEP, end_time))

    def first_damping_after(self, time: float) -> float:
        """s: when the first targets with Kp = 0 went out at or after `time` (inf: none did)."""
        return next((t for t, message in self.targets if t >= time and not any(message.kp)), np.inf)


def standing_messages(
    quaternion_WB=(1.0, 0.0, 0.0, 0.0), joint_positions=None, remote: rc_command_lcmt | None = None
) -> dict[str, bytes]:
    """A bridge's messages of a Go1 standing still at `joint_positions` (default pose), trunk at `quaternion_WB`."""
    state = state_estimator_lcmt()
    state.quat = list(quaternion_WB)
    leg = leg_control_data_lcmt()
    q = constants.DEFAULT_JOINT_ANGLES if joint_positions is None else np.asarray(joint_positions)
    leg.q = motors_from_joints(q).tolist()
    remote = remote if remote is not None else rc_command_lcmt()
    return {STATE_CHANNEL: state.encode(), LEG_CHANNEL: leg.encode(), REMOTE_CHANNEL: remote.encode()}


def _tilted(angle: float) -> tuple[float, ...]:
    return (float(np.cos(angle / 2)), float(np.sin(angle / 2)), 0.0, 0.0)


def _past_limit() -> dict[str, bytes]:
    q = constants.DEFAULT_JOINT_ANGLES.copy()
    q[2] = constants.JOINT_LOWER_LIMITS[2] - 0.3  # FR calf folded past its stop
    return standing_messages(joint_positions=q)


def _non_finite() -> dict[str, bytes]:
    leg = leg_control_data_lcmt.decode(standing_messages()[LEG_CHANNEL])
    leg.qd = [float("nan")] + list(leg.qd[1:])
    return {**standing_messages(), LEG_CHANNEL: leg.encode()}


def _stop_switch() -> dict[str, bytes]:
    remote = rc_command_lcmt()
    remote.left_lower_left_switch = 1
    return standing_messages(remote=remote)


SAFETY_TRIGGERS: dict[str, Callable[[], dict[str, bytes]]] = {
    "stale state": lambda: {},
    "stale remote": lambda: {
        channel: data for channel, data in standing_messages().items() if channel != REMOTE_CHANNEL
    },
    "non-finite value": _non_finite,
    "tilt": lambda: standing_messages(quaternion_WB=_tilted(np.radians(70.0))),
    "joint past limit": _past_limit,
    "stop input (remote)": _stop_switch,
    "bad message (wrong type)": lambda: {
        **standing_messages(),
        STATE_CHANNEL: bytes(8) + standing_messages()[STATE_CHANNEL][8:],
    },
    "bad message (wrong size)": lambda: {**standing_messages(), STATE_CHANNEL: standing_messages()[STATE_CHANNEL][:-4]},
}
"""The bridge's messages of each broken input (the stale state publishes nothing, the stale remote no rc_command)."""


def damping_latency(
    trigger: str, trigger_time: float = 0.30125, policy: str = "paloco", use_remote: bool = True
) -> tuple[float, Deployment, ScriptedBridge]:
    """s from the broken input to the first damping targets, for a controller standing on a scripted bridge.

    The default trigger time is just after a tick's targets went out, the worst phase. For a stale stream the
    trigger is its last message's time plus its timeout.
    """
    lcm = DrakeLcm("memq://")
    config = SafetyConfig(stand_up_duration=0.1, use_remote=use_remote)
    deployment = Deployment(build_deploy_diagram(lcm, policy, config))
    bridge = ScriptedBridge(lcm)
    deployment.request(Request.STAND)
    broken = SAFETY_TRIGGERS[trigger]
    last_good = [0.0]

    def messages(time: float) -> dict[str, bytes]:
        if time < trigger_time:
            last_good[0] = time
            return standing_messages()
        return broken()

    timeout = {"stale state": config.state_timeout, "stale remote": config.remote_timeout}.get(trigger)
    bridge.run(deployment, trigger_time + (timeout or 0.0) + 0.1, messages)
    start = last_good[0] + timeout if timeout is not None else trigger_time
    return bridge.first_damping_after(start) - start, deployment, bridge


def policy_overflowing_when_walking(policy: str = "mefa") -> torch.nn.Module:
    """`policy` (a student or residual) with its actor's first layer reading the command's vx with weight 3e38:
    its output is the policy's own at a zero command (all that a controller not WALKING gives o_t) and NaN at
    1 m/s (the first layer overflows float32 to infinity, the next ones make NaN of it): a policy whose output
    turns non-finite once it walks. Its weights are finite, so save_policy writes it and load_policy reads it."""
    module = load_policy(policy)
    student = module.student if isinstance(module, ResidualPolicy) else module
    with torch.no_grad():
        student.actor[0].weight[:, OBSERVATION_SLICES["command"].start] = 3e38
    return module


def non_finite_policy_latency(
    policy: torch.nn.Module | str, walk_time: float = 0.30125
) -> tuple[float, float, Deployment, ScriptedBridge]:
    """(s from the policy tick whose q* is first non-finite to the first damping targets after it, that tick's
    time s, the run, the bridge), for a controller on a scripted bridge standing up, then walking at 1 m/s from
    `walk_time`; inf for both when its q* stays finite. The tick's time is the 50 Hz event that made the q*."""
    lcm = DrakeLcm("memq://")
    deployment = Deployment(build_deploy_diagram(lcm, policy, SafetyConfig(stand_up_duration=0.1)))
    bridge = ScriptedBridge(lcm)
    mixer = deployment.deploy.controller.mixer
    mixer_context = mixer.GetMyContextFromRoot(deployment.context)
    deployment.request(Request.STAND)
    bridge.run(deployment, walk_time, lambda time: standing_messages())
    deployment.request(Request.WALK)
    deployment.set_command((1.0, 0.0, 0.0))
    output_time = np.inf
    for end_time in np.arange(1, int(round(0.2 / LOCKSTEP_STEP)) + 1) * LOCKSTEP_STEP + walk_time:
        bridge.run(deployment, end_time, lambda time: standing_messages())
        q_star = mixer.get_joint_target_output_port().Eval(mixer_context)
        if not np.isfinite(output_time) and not np.all(np.isfinite(q_star)):
            ticks = np.floor((deployment.time - TICK_OFFSET) / CONTROL_PERIOD + 1e-9)
            output_time = float(ticks * CONTROL_PERIOD + TICK_OFFSET)
    return bridge.first_damping_after(output_time) - output_time, output_time, deployment, bridge


@dataclass
class LcmWalk:
    """A scenario run with the simulated Go1 and the deploy controller over LCM (memq://)."""

    robot: SimRobot
    deployment: Deployment
    walk_start: float
    """s; when the policy took over (the scenario's t = 0 is this time minus its 1 s of standing)."""
    tick_compute: np.ndarray
    """s of wall clock the controller's Simulator took per 50 Hz period."""


def run_over_lcm(scenario: Scenario, policy: str = "paloco", config: SafetyConfig | None = None) -> LcmWalk:
    """`scenario` (a walk or kick) over LCM: stand up, then its command schedule with its pushes, shifted so the
    policy starts 1 s before the scenario's first command (the evaluation's second of standing)."""
    lcm = DrakeLcm("memq://")
    config = config if config is not None else SafetyConfig()
    stood_up = STAND_REQUEST_TIME + config.stand_up_duration + 2 * CONTROL_PERIOD
    policy_start = stood_up + WALK_DELAY
    shift = policy_start - scenario.command_schedule[0][0]
    shifted = Scenario(
        scenario.name,
        scenario.description,
        scenario.duration + shift,
        force_windows=tuple(
            type(window)(window.start + shift, window.duration, window.force, window.frame)
            for window in scenario.all_force_windows
        ),
        terrain=scenario.terrain,
    )
    robot = SimRobot(build_sim_robot_diagram(lcm, shifted), shifted)
    deployment = Deployment(build_deploy_diagram(lcm, policy, config))
    compute: list[float] = []

    class TimedDeployment:
        time = property(lambda self: deployment.time)

        def advance_to(self, time: float) -> None:
            start = time_module.perf_counter()
            deployment.advance_to(time)
            compute.append(time_module.perf_counter() - start)

    timed = TimedDeployment()
    deployment.request(Request.STAND)
    run_in_lockstep([robot, timed], policy_start)
    deployment.request(Request.WALK)
    schedule = [(t + shift, command) for t, *command in scenario.command_schedule]
    compute.clear()
    for k, (start, command) in enumerate(schedule):
        end = schedule[k + 1][0] if k + 1 < len(schedule) else shifted.duration
        run_in_lockstep([robot, timed], max(start, deployment.time))
        deployment.set_command(command)
        run_in_lockstep([robot, timed], end)
    per_tick = np.add.reduceat(np.array(compute), np.arange(0, len(compute), int(round(CONTROL_PERIOD / 0.00125))))
    return LcmWalk(robot, deployment, policy_start, per_tick)


def forward_speed_and_fall(times: np.ndarray, states: np.ndarray, indexing, start: float, end: float):
    """Mean v_WB_B x over [start, end] s and whether the trunk fell (flat ground), from logged Go1 states."""
    quaternion = states[:, indexing.quaternion]
    v_WB_B = express_in_body(quaternion, states[:, indexing.linear_velocity])
    window = (times >= start) & (times <= end)
    height = states[:, indexing.position[2]]
    fell = has_fallen(quaternion, height, np.array([0.0, 0.0, 1.0])).any()
    return float(v_WB_B[window, 0].mean()), bool(fell)


def evaluation_speed_and_fall(scenario: Scenario, policy: str = "paloco") -> tuple[float, bool]:
    """The same figures from the in-process Drake evaluation of `scenario`."""
    from paloco_drake.evaluation import build_evaluation_diagram, run_scenario

    log = run_scenario(build_evaluation_diagram(scenario, policy), scenario)
    window = (log.time >= 3.0) & (log.time <= scenario.duration)
    return float(log.v_WB_B[window, 0].mean()), log.fell


def lcm_speed_and_fall(run: LcmWalk, scenario: Scenario) -> tuple[float, bool]:
    times, states = run.robot.logged_states()
    shift = run.walk_start - scenario.command_schedule[0][0]
    return forward_speed_and_fall(times, states, run.robot.sim.scene.indexing, 3.0 + shift, scenario.duration + shift)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m paloco_drake.deploy.bench", description=__doc__.split("\n")[0])
    parser.add_argument("--policy", default="paloco")
    parser.add_argument("--json", action="store_true")
    arguments = parser.parse_args(argv)
    figures: dict[str, object] = {}
    for scenario in (walk(10.0), kick(8.0)):
        wall = time_module.perf_counter()
        run = run_over_lcm(scenario, arguments.policy)
        lcm_wall = time_module.perf_counter() - wall
        speed, fell = lcm_speed_and_fall(run, scenario)
        reference_speed, reference_fell = evaluation_speed_and_fall(scenario, arguments.policy)
        figures[scenario.name] = {
            "lcm_speed": speed,
            "evaluation_speed": reference_speed,
            "speed_difference": speed - reference_speed,
            "lcm_fell": fell,
            "evaluation_fell": reference_fell,
            "lcm_wall_s": lcm_wall,
            "modes": [f"{t:.3f} {mode.name} {reason}" for t, mode, reason in run.deployment.transitions],
        }
        if scenario.name == "walk":
            figures["tick_compute_ms"] = {
                "mean": float(run.tick_compute.mean() * 1e3),
                "worst": float(run.tick_compute.max() * 1e3),
                "ticks": int(run.tick_compute.size),
            }
    latencies = {}
    for trigger in SAFETY_TRIGGERS:
        latency, deployment, _ = damping_latency(trigger, policy=arguments.policy)
        latencies[trigger] = {
            "ms": latency * 1e3,
            "mode": deployment.mode.name,
            "reason": deployment.transitions[-1][2],
        }
    for trigger in ("stop input (operator)",):
        latency, deployment = operator_stop_latency(arguments.policy)
        latencies[trigger] = {
            "ms": latency * 1e3,
            "mode": deployment.mode.name,
            "reason": deployment.transitions[-1][2],
        }
    latency, output_time, deployment, _ = non_finite_policy_latency(policy_overflowing_when_walking())
    latencies["non-finite policy output (mefa overflowing when walking)"] = {
        "ms": latency * 1e3,
        "mode": deployment.mode.name,
        "reason": next((reason for _, _, reason in deployment.transitions if "q*" in reason), None),
    }
    figures["damping_latency"] = latencies
    if arguments.json:
        print(json.dumps(figures, indent=2))
    else:
        for name, value in figures.items():
            print(name, json.dumps(value, indent=2))
    return 0


def operator_stop_latency(policy: str = "paloco", trigger_time: float = 0.30125) -> tuple[float, Deployment]:
    """s from an operator's stop request (held from `trigger_time`) to the first damping targets."""
    lcm = DrakeLcm("memq://")
    deployment = Deployment(build_deploy_diagram(lcm, policy, SafetyConfig(stand_up_duration=0.1)))
    bridge = ScriptedBridge(lcm)
    deployment.request(Request.STAND)
    bridge.run(deployment, trigger_time, lambda time: standing_messages())
    if deployment.mode != Mode.STANDING:
        raise RuntimeError(f"the controller did not stand up: {deployment.transitions}")
    deployment.request(Request.STOP)
    bridge.run(deployment, trigger_time + 0.1, lambda time: standing_messages())
    return bridge.first_damping_after(trigger_time) - trigger_time, deployment


if __name__ == "__main__":
    raise SystemExit(main())
