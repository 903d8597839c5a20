"""``python -m paloco_drake.deploy --policy paloco``: the deploy controller at real time, on the Go1's LCM bridge.

The controller starts in damping. Requests, from the keyboard (a line and Enter), from ``--at TIME REQUEST`` or,
with ``--remote``, from the remote's switches (``paloco_drake.deploy.safety``):

    s            stand up (from damping: move to the default pose)
    w            walk (from standing: the policy takes over)
    x            stop (damping)
    c VX VY WZ   the command, m/s, m/s, rad/s (without --remote; the sticks give it with --remote)

Each request acts once, the same one again included (``s`` after a fault stands up again, or says why not);
``x`` damps until the next request.

``--sim-robot`` runs the simulated Go1 (``paloco_drake.deploy.sim_robot``) in this process on LCM's in-process
provider, for a dry run on a desk. Every message in and out goes to an LCM log (``--log``).
"""

from __future__ import annotations

import argparse
import select
import sys
import time as time_module
from pathlib import Path

import numpy as np

from paloco_drake.cli import OneLineErrorParser, check_command, finite_float, output_file_problem

REQUEST_NAMES = ("stand", "walk", "stop")


def _parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineErrorParser(
        prog="python -m paloco_drake.deploy", description="Run a policy on a Go1 through its LCM bridge."
    )
    parser.add_argument("--policy", default="paloco", help="a student or PA-LOCO policy: a shipped name or a file")
    parser.add_argument("--lcm-url", default=None, help="LCM URL (default: LCM's own default, the bridge's network)")
    parser.add_argument("--remote", action="store_true", help="commands and requests from the remote (rc_command)")
    parser.add_argument(
        "--command",
        type=finite_float,
        nargs=3,
        metavar=("VX", "VY", "WZ"),
        default=None,
        help="the operator's command (default 0 0 0; the keyboard's c changes it)",
    )
    parser.add_argument(
        "--at",
        nargs=2,
        action="append",
        default=[],
        metavar=("TIME", "REQUEST"),
        help=f"a request ({', '.join(REQUEST_NAMES)}) at TIME s after the start; repeatable",
    )
    parser.add_argument("--duration", type=finite_float, default=None, help="s to run (default: until Ctrl-C)")
    parser.add_argument("--log", type=Path, default=None, help="LCM log file (default runs/deploy/DATE_TIME.lcmlog)")
    parser.add_argument("--sim-robot", action="store_true", help="run the simulated Go1 in this process (memq://)")
    parser.add_argument(
        "--scenario",
        default="stand",
        choices=("stand", "walk", "kick", "random_pushes"),
        help="with --sim-robot: the simulated robot's terrain and pushes (default stand)",
    )
    arguments = parser.parse_args(argv)
    check_command(parser, arguments.command)
    if arguments.duration is not None and not arguments.duration > 0.0:
        parser.error(f"--duration must be positive, got {arguments.duration:g}")
    schedule = []
    for time_text, name in arguments.at:
        try:
            at_time = finite_float(time_text)
        except argparse.ArgumentTypeError as error:
            parser.error(f"--at TIME: {error}")
        if at_time < 0.0:
            parser.error(f"--at TIME must be >= 0, got {at_time:g}")
        if name not in REQUEST_NAMES:
            parser.error(f"--at REQUEST must be one of {', '.join(REQUEST_NAMES)}, got {name!r}")
        schedule.append((at_time, name))
    arguments.schedule = sorted(schedule)
    if arguments.sim_robot and arguments.lcm_url not in (None, "memq://"):
        parser.error("--sim-robot runs on LCM's in-process provider: leave --lcm-url out (or give memq://)")
    if arguments.remote and arguments.command is not None:
        parser.error("--remote takes the command from the sticks: leave --command out")
    if arguments.remote and arguments.sim_robot:
        parser.error("the simulated robot has no remote: leave --remote out with --sim-robot")
    return arguments


def _keyboard_lines() -> list[str]:
    """Lines waiting on stdin (none when stdin is not a terminal or pipe with something to read)."""
    lines = []
    try:
        while select.select([sys.stdin], [], [], 0.0)[0]:
            line = sys.stdin.readline()
            if not line:
                break
            lines.append(line.strip())
    except (OSError, ValueError):
        pass
    return lines


def main(argv: list[str] | None = None) -> int:
    arguments = _parse_arguments(argv)

    def fail(message: str) -> int:
        print(f"error: {message}", file=sys.stderr)
        return 2

    from pydrake.lcm import DrakeLcm

    from paloco_drake.deploy.controller import (
        CONTROL_PERIOD,
        Deployment,
        PolicyNotDeployable,
        build_deploy_diagram,
        deployable_policy,
        run_in_lockstep,
    )
    from paloco_drake.deploy.message_log import MessageLog
    from paloco_drake.deploy.messages import TARGETS_CHANNEL
    from paloco_drake.deploy.safety import Request, SafetyConfig
    from paloco_drake.policies import PolicyLoadError

    log_path = arguments.log or Path("runs/deploy") / f"{time_module.strftime('%Y%m%d_%H%M%S')}.lcmlog"
    problem = output_file_problem(log_path)
    if problem is not None:
        return fail(f"--log: {problem}")
    try:
        policy = deployable_policy(arguments.policy)
    except (PolicyLoadError, PolicyNotDeployable) as error:
        return fail(str(error))

    url = "memq://" if arguments.sim_robot else arguments.lcm_url
    lcm = DrakeLcm(url) if url is not None else DrakeLcm()
    deployment = Deployment(build_deploy_diagram(lcm, policy, SafetyConfig(use_remote=arguments.remote)))
    runs = [deployment]
    if arguments.sim_robot:
        from paloco_drake.deploy.sim_robot import SimRobot, build_sim_robot_diagram
        from paloco_drake.scenarios import make_scenario

        scenario = make_scenario(arguments.scenario, arguments.duration)
        runs = [SimRobot(build_sim_robot_diagram(lcm, scenario), scenario), deployment]
    else:
        deployment.simulator.set_target_realtime_rate(1.0)
    if not arguments.remote:
        deployment.set_command(arguments.command or (0.0, 0.0, 0.0))
    message_log = MessageLog(lcm, log_path)
    print(
        f"deploy: {arguments.policy} on {lcm.get_lcm_url()}{' with the simulated Go1' if arguments.sim_robot else ''}; "
        f"damping until a stand request; logging to {log_path}",
        flush=True,
    )
    requests = {"stand": Request.STAND, "s": Request.STAND, "walk": Request.WALK, "w": Request.WALK}
    requests.update({"stop": Request.STOP, "x": Request.STOP})
    schedule = list(arguments.schedule)
    reported = 0
    end_time = arguments.duration if arguments.duration is not None else np.inf
    failure: str | None = None
    try:
        while deployment.time < end_time:
            for line in _keyboard_lines():
                words = line.split()
                if words and words[0] in requests:
                    deployment.request(requests[words[0]])
                elif words and words[0] == "c" and len(words) == 4 and not arguments.remote:
                    try:
                        deployment.set_command([float(word) for word in words[1:]])
                    except ValueError:
                        print(f"deploy: not a command: {line!r}", flush=True)
                elif words:
                    print(f"deploy: unknown input {line!r} (s, w, x, c VX VY WZ)", flush=True)
            while schedule and schedule[0][0] <= deployment.time:
                deployment.request(requests[schedule.pop(0)[1]])
            target = min(deployment.time + CONTROL_PERIOD, end_time)
            if arguments.sim_robot:
                run_in_lockstep(runs, target, realtime=True)
            else:
                deployment.advance_to(target)
            for at_time, mode, reason in deployment.transitions[reported:]:
                print(f"deploy: t = {at_time:7.3f} s  {mode.name:<11}  {reason}", flush=True)
            reported = len(deployment.transitions)
    except KeyboardInterrupt:
        print("deploy: interrupted", flush=True)
    except Exception as error:  # noqa: BLE001 - whatever stopped the loop, the robot must be left damped
        failure = f"the control loop stopped at t = {deployment.time:.3f} s: {_one_line(error)}"
    if failure is None:
        # Leave the robot damped: the bridge holds the last targets it received.
        try:
            deployment.request(Request.STOP)
            stop_time = deployment.time + 2 * CONTROL_PERIOD
            if arguments.sim_robot:
                run_in_lockstep(runs, stop_time)
            else:
                deployment.advance_to(stop_time)
        except (Exception, KeyboardInterrupt) as error:  # noqa: BLE001 - as above
            failure = f"stopping into damping failed at t = {deployment.time:.3f} s: {_one_line(error)}"
    if failure is not None:
        # Past the Simulator, which may be what failed: damping targets straight onto the LCM (and into the log).
        data = deployment.damping_targets_message().encode()
        lcm.Publish(TARGETS_CHANNEL, data)
        message_log.write(TARGETS_CHANNEL, data)
    message_log.close()
    if failure is not None:
        print(f"error: {failure}; sent damping targets on {TARGETS_CHANNEL} directly", file=sys.stderr)
        return 1
    print(f"deploy: stopped in damping at t = {deployment.time:.2f} s; {message_log.count} messages in {log_path}")
    return 0


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


if __name__ == "__main__":
    sys.exit(main())
