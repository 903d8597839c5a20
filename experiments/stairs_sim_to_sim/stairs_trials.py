"""The arguments and trials shared by the Drake stairs scripts here (tread_times.py, riser_contacts.py,
contact_sweep.py): a policy, how many of the suite's drake_stairs_<H>cm_heading trials (``paloco_drake.evaluate``'s
start shifts at seed 1), and the step height; and the policies of the scripts that take several (load_policies).
Bad input is a one-line error before any run."""

from __future__ import annotations

import argparse


def stairs_trials(description: str, argv: list[str] | None):
    """(policy name, policy module, Protocol, start shifts) from the command line."""
    from paloco_drake.cli import OneLineErrorParser

    parser: argparse.ArgumentParser = OneLineErrorParser(description=description)
    parser.add_argument("policy", help="a shipped policy's name or a deployable policy file")
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--step-height", type=float, default=0.05, help="m")
    arguments = parser.parse_args(argv)
    if not 1 <= arguments.trials <= 1000:
        parser.error(f"--trials must be in [1, 1000], got {arguments.trials}")
    import torch

    from paloco_drake.evaluate import Protocol, hit_times
    from paloco_drake.policies import PolicyLoadError, load_policy

    try:
        protocol = Protocol("walk", terrain="stairs", step_height=arguments.step_height, hold_heading=True)
    except ValueError as error:
        parser.error(str(error))
    try:
        policy = load_policy(arguments.policy)
    except PolicyLoadError as error:
        parser.error(str(error))
    torch.set_num_threads(1)
    return arguments.policy, policy, protocol, hit_times(protocol, arguments.trials, seed=1)


def load_policies(parser: argparse.ArgumentParser, names: list[str]) -> None:
    """Loads every named policy before any run (a bad one is the parser's one-line error), and keeps torch to one
    thread: the scripts run one policy step at a time."""
    import torch

    from paloco_drake.policies import PolicyLoadError, load_policy

    for name in names:
        try:
            load_policy(name)
        except PolicyLoadError as error:
            parser.error(str(error))
    torch.set_num_threads(1)


def hold_the_heading(env) -> None:
    """Drake's heading hold on a MuJoCo env, for the next step: wz = clip(0.5 wrap(0 - yaw), +-1) per world
    (paloco_drake.heading), vx 1 m/s. The next observation carries it (a rebuild now would push o_t
    into H_t twice)."""
    import numpy as np

    from paloco_drake.heading import HEADING_HOLD_GAIN, MAX_YAW_RATE_COMMAND, heading_hold_yaw_rate

    R_WB = np.asarray(env.robot_quantities().R_WB)
    yaw = np.arctan2(R_WB[:, 1, 0], R_WB[:, 0, 0])
    wz = heading_hold_yaw_rate(np.zeros_like(yaw), yaw, HEADING_HOLD_GAIN, MAX_YAW_RATE_COMMAND)
    commands = np.stack([np.ones(env.num_envs), np.zeros(env.num_envs), wz], axis=1)
    env.hold_commands(commands, rebuild_observation=False)
