"""Closed-loop Go1 scenarios in Drake: ``python -m paloco_drake.simulate``.

Writes to --out: ``log.csv`` (time, trunk pose and velocity, joint positions, velocities,
torques and targets, applied force, command, foot contacts), ``summary.png`` (trunk
velocity against the command, trunk height, applied force, foot contact pattern) and,
with --html, ``replay.html`` (a Meshcat replay that opens in a browser).
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from paloco_drake.cli import (
    OneLineErrorParser,
    add_go1_model_arguments,
    go1_model_from_arguments,
    output_folder_problem,
    policy_problem,
)


def _parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    from paloco_drake.policies import DEFAULT_POLICY, SHIPPED_POLICIES
    from paloco_drake.scenarios import DEFAULT_SCENARIO, SCENARIOS

    parser = OneLineErrorParser(
        prog="python -m paloco_drake.simulate", description="Run a closed-loop Go1 scenario in Drake."
    )
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO, help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds (scenario default if omitted)")
    parser.add_argument(
        "--command",
        type=float,
        nargs=3,
        metavar=("VX", "VY", "WZ"),
        default=None,
        help="velocity command in m/s, m/s, rad/s (walk and kick)",
    )
    parser.add_argument(
        "--pendulum-mass",
        type=float,
        default=None,
        metavar="KG",
        help="bob mass of the pendulum scenario (default 2.2; the protocol's masses are 2.2 and 4.6)",
    )
    parser.add_argument(
        "--scenario-file", type=Path, default=None, help="a scenario YAML file (see paloco_drake.scenarios) instead"
    )
    parser.add_argument(
        "--policy",
        default=DEFAULT_POLICY,
        help=f"a shipped policy ({', '.join(SHIPPED_POLICIES)}) or the path of a policy .pt file",
    )
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: runs/simulate/SCENARIO)")
    parser.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat, at real time")
    parser.add_argument("--html", action="store_true", help="save a Meshcat replay as replay.html in --out")
    add_go1_model_arguments(parser)
    return parser.parse_args(argv)


def write_log_csv(log, path: Path) -> None:
    columns = log.columns()
    names = list(columns)
    table = np.column_stack([columns[name] for name in names])
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(names)
        writer.writerows(np.round(table, 7).tolist())


MAX_DURATION = 3600.0
"""s; the longest simulated run simulate accepts."""


def main(argv: list[str] | None = None) -> int:
    arguments = _parse_arguments(argv)

    def fail(message: str) -> int:
        print(f"error: {message}", file=sys.stderr)
        return 2

    from paloco_drake.policies import PolicyLoadError, load_policy
    from paloco_drake.scenarios import load_scenario, make_scenario
    from paloco_drake.typed_yaml import ConfigError

    # Every input is checked before any work: duration, command, scenario options, policy, output folder.
    if arguments.duration is not None and not (np.isfinite(arguments.duration) and arguments.duration > 0.0):
        return fail(f"--duration must be positive and finite, got {arguments.duration}")
    if arguments.duration is not None and arguments.duration > MAX_DURATION:
        return fail(f"--duration {arguments.duration:g} s is longer than the {MAX_DURATION:g} s a run may take")
    try:
        if arguments.scenario_file is not None:
            if arguments.command is not None or arguments.pendulum_mass is not None:
                return fail("--scenario-file holds the whole scenario: --command and --pendulum-mass do not apply")
            scenario = load_scenario(arguments.scenario_file)
            if arguments.duration is not None:
                scenario = replace(scenario, duration=arguments.duration)
        else:
            scenario = make_scenario(
                arguments.scenario, arguments.duration, arguments.command, bob_mass=arguments.pendulum_mass
            )
    except KeyError as error:
        return fail(error.args[0])
    except (ValueError, ConfigError) as error:
        return fail(
            str(error).replace("takes no command", "takes no --command").replace("no bob_mass", "no --pendulum-mass")
        )
    try:
        policy = load_policy(arguments.policy)
    except PolicyLoadError as error:
        return fail(str(error))
    problem = policy_problem(policy)
    if problem is not None:
        return fail(f"policy {arguments.policy!r}: {problem}")
    out = arguments.out if arguments.out is not None else Path("runs") / "simulate" / scenario.name
    problem = output_folder_problem(out)
    if problem is not None:
        return fail(problem)
    from paloco_drake.go1_model import Go1ModelError

    try:
        go1_model = go1_model_from_arguments(arguments)
    except Go1ModelError as error:
        return fail(f"--go1-model: {error}")

    from paloco_drake.evaluation import build_evaluation_diagram, needs_sampled_output_ports, run_scenario
    from paloco_drake.plotting import plot_simulation_log

    meshcat = None
    if arguments.meshcat or arguments.html:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    print(f"scenario {scenario.name}: {scenario.description}; {scenario.duration:g} s; policy {arguments.policy}")
    plant_config = None
    if go1_model is not None:
        from paloco_drake.scene import PlantConfig

        plant_config = PlantConfig(go1_model=go1_model, sampled_output_ports=needs_sampled_output_ports(policy))
    evaluation = build_evaluation_diagram(scenario, policy, plant_config=plant_config, meshcat=meshcat)
    for note in evaluation.scene.go1.notes if go1_model is not None else ():
        print(f"go1 model: {note}")
    try:
        log = run_scenario(evaluation, scenario, realtime_rate=1.0 if arguments.meshcat else 0.0, meshcat=meshcat)
    except RuntimeError as error:  # e.g. a policy output that is not finite, with where and when
        return fail(str(error).strip().splitlines()[0])

    out.mkdir(parents=True, exist_ok=True)
    write_log_csv(log, out / "log.csv")
    plot_simulation_log(log, out / "summary.png", title=f"{scenario.name} ({arguments.policy})")
    if arguments.html:
        (out / "replay.html").write_text(meshcat.StaticHtml())
    print(
        f"simulated {log.time[-1]:.2f} s in {log.wall_time:.2f} s of wall clock: "
        f"real-time factor {log.real_time_factor:.1f}"
    )
    print(
        f"trunk height {log.trunk_height.min():.3f}..{log.trunk_height.max():.3f} m, final position "
        f"({log.p_WB[-1, 0]:+.3f}, {log.p_WB[-1, 1]:+.3f}) m, {'FELL' if log.fell else 'stayed up'}"
    )
    if log.pendulum is not None:
        pendulum = log.pendulum
        strike, total = pendulum.first_strike_impulse_W, pendulum.delivered_impulse_W
        print(
            f"pendulum ({pendulum.config.bob_mass} kg): contact from t = {pendulum.contact_start_time:.3f} s; "
            f"delivered impulse (N s, world x y z) first strike "
            f"({strike[0]:+.2f}, {strike[1]:+.2f}, {strike[2]:+.2f}), "
            f"in all ({total[0]:+.2f}, {total[1]:+.2f}, {total[2]:+.2f})"
        )
    print(
        f"wrote {out / 'log.csv'} and {out / 'summary.png'}" + (f" and {out / 'replay.html'}" if arguments.html else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
