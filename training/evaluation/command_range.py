"""``python -m training.evaluation.command_range --policy NAME``: does a policy follow the joystick's whole command
range? Each command of COMMAND_GRID is held in its own worlds for the whole episode (flat ground, the model's joints
and motors, no pushes: training.evaluation.protocols.evaluation_env_config), and the trunk's mean velocity and yaw
rate over the steps after the settling time are compared with it.

A command's component is followed when the mean is within ``--tolerance`` (a fraction, 0.15 by default) of it:
|achieved - commanded| <= tolerance |commanded|; its zero components are reported (the cross-axis drift) but not
judged. Figures are means over a command's worlds that stayed up; a fallen world (a termination before the time
limit) is counted in ``survival_rate`` and left out of the means.

    python -m training.evaluation.command_range --policy paloco [--worlds-per-command 4] [--json]
"""

from __future__ import annotations

import sys

import numpy as np

from paloco_drake.cli import OneLineErrorParser, check_seed, finite_float

COMMAND_GRID: tuple[tuple[float, float, float], ...] = (
    # each axis alone, at half and full range, both signs
    (0.5, 0.0, 0.0),
    (1.0, 0.0, 0.0),
    (-0.5, 0.0, 0.0),
    (-1.0, 0.0, 0.0),
    (0.0, 0.5, 0.0),
    (0.0, 1.0, 0.0),
    (0.0, -0.5, 0.0),
    (0.0, -1.0, 0.0),
    (0.0, 0.0, 0.5),
    (0.0, 0.0, 1.0),
    (0.0, 0.0, -0.5),
    (0.0, 0.0, -1.0),
    # walking while turning, and all three at once
    (1.0, 0.0, 0.5),
    (1.0, 0.0, -1.0),
    (0.5, 0.5, 0.5),
    (-0.5, -0.5, -0.5),
)
"""(vx m/s, vy m/s, wz rad/s): the joystick's range is the trained one (paloco_drake.observation.TRAINED_COMMAND_LIMITS,
1 m/s and 1 rad/s)."""

DEFAULT_TOLERANCE = 0.15
"""A component is followed within this fraction of it."""

AXES = ("vx", "vy", "wz")


def command_range(
    policy,
    base_config,
    commands=COMMAND_GRID,
    worlds_per_command: int = 4,
    duration: float = 10.0,
    settle: float = 2.0,
    seed: int = 0,
    tolerance: float = DEFAULT_TOLERANCE,
) -> dict:
    """Every command's achieved means and whether each non-zero component is within tolerance (module docstring)."""
    from training.env.go1_env import Go1MujocoEnv
    from training.evaluation.protocols import (
        check_step,
        env_config_for_policy,
        evaluation_env_config,
        policy_runner,
    )

    commands = np.asarray(commands, dtype=float).reshape(-1, 3)
    per_world = np.repeat(commands, worlds_per_command, axis=0)
    config = evaluation_env_config(base_config, per_world.shape[0], duration, (0.0, 0.0, 0.0), seed)
    groups, act = policy_runner(policy)
    env = Go1MujocoEnv(env_config_for_policy(config, policy), observation_groups=groups)
    try:
        env.hold_commands(per_world)
        settle_steps = int(round(settle / env.dt))
        alive = np.ones(per_world.shape[0], dtype=bool)
        sums = np.zeros((per_world.shape[0], 3))
        counted = 0
        obs = env.get_observations()
        for step in range(env.max_episode_length - 1):  # the last step resets every world
            actions = act(obs)
            obs, _, dones, extras = env.step(actions)
            check_step(actions, extras, step, env.dt)
            alive &= ~(dones.numpy() & ~extras["time_outs"].numpy())
            if step >= settle_steps:
                quantities = env.robot_quantities()
                achieved = np.concatenate(
                    [np.asarray(quantities.v_WB_B)[:, :2], np.asarray(quantities.w_WB_B)[:, 2:3]], axis=1
                )
                sums += achieved
                counted += 1
    finally:
        env.close()
    means = sums / max(counted, 1)
    rows = []
    for k, command in enumerate(commands):
        worlds = slice(k * worlds_per_command, (k + 1) * worlds_per_command)
        up = alive[worlds]
        achieved = means[worlds][up].mean(axis=0) if up.any() else np.full(3, np.nan)
        judged = {
            axis: bool(abs(achieved[i] - command[i]) <= tolerance * abs(command[i]))
            for i, axis in enumerate(AXES)
            if command[i] != 0.0
        }
        rows.append(
            {
                "command": command.tolist(),
                "achieved": achieved.tolist(),
                "ratio": {axis: float(achieved[i] / command[i]) for i, axis in enumerate(AXES) if command[i] != 0.0},
                "within": judged,
                "survival_rate": float(up.mean()),
            }
        )
    followed = [row for row in rows if row["survival_rate"] == 1.0 and all(row["within"].values())]
    ratios = [ratio for row in rows for ratio in row["ratio"].values()]
    return {
        "tolerance": tolerance,
        "worlds_per_command": worlds_per_command,
        "duration_s": duration,
        "settle_s": settle,
        "commands_followed": len(followed),
        "commands": len(rows),
        "all_followed": len(followed) == len(rows),
        "lowest_ratio": float(np.nanmin(ratios)),
        "highest_ratio": float(np.nanmax(ratios)),
        "per_command": rows,
    }


def _arguments(argv):
    parser = OneLineErrorParser(prog="python -m training.evaluation.command_range", description=__doc__.splitlines()[0])
    parser.add_argument("--policy", required=True, help="a shipped policy name or a policy .pt file")
    parser.add_argument("--preset", default="cpu", help="env preset (its observation noise and model)")
    parser.add_argument("--worlds-per-command", type=int, default=4)
    parser.add_argument("--duration", type=finite_float, default=10.0, help="s; episode length")
    parser.add_argument("--settle", type=finite_float, default=2.0, help="s after spawn before figures are taken")
    parser.add_argument("--tolerance", type=finite_float, default=DEFAULT_TOLERANCE, help="fraction of each command")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print one JSON line instead of a table")
    arguments = parser.parse_args(argv)
    check_seed(parser, "--seed", arguments.seed)
    if arguments.worlds_per_command < 1:
        parser.error(f"--worlds-per-command must be at least 1, got {arguments.worlds_per_command}")
    if not arguments.duration > arguments.settle >= 0:
        parser.error(f"--duration must exceed --settle >= 0, got {arguments.duration} and {arguments.settle}")
    if not 0 < arguments.tolerance < 1:
        parser.error(f"--tolerance must be a fraction in (0, 1), got {arguments.tolerance}")
    return arguments


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)
    from paloco_drake.policies import PolicyLoadError, load_policy
    from paloco_drake.typed_yaml import ConfigError
    from training.env.config import load_env_config
    from training.evaluation.protocols import NonFiniteError, json_line

    try:
        policy = load_policy(arguments.policy)
        base = load_env_config(arguments.preset)
    except (PolicyLoadError, ConfigError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    try:
        figures = command_range(
            policy,
            base,
            worlds_per_command=arguments.worlds_per_command,
            duration=arguments.duration,
            settle=arguments.settle,
            seed=arguments.seed,
            tolerance=arguments.tolerance,
        )
    except NonFiniteError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    figures["policy"] = arguments.policy
    if arguments.json:
        print(json_line(figures))
        return 0
    print(
        f"{arguments.policy}: {figures['commands_followed']} of {figures['commands']} commands followed within "
        f"{100 * figures['tolerance']:.0f} % (ratios {figures['lowest_ratio']:.2f}-{figures['highest_ratio']:.2f})"
    )
    print("   vx*    vy*    wz*  |     vx     vy     wz  | survival  followed")
    for row in figures["per_command"]:
        c, a = row["command"], row["achieved"]
        marks = " ".join(f"{axis}{'+' if ok else '-'}" for axis, ok in row["within"].items())
        print(
            f"{c[0]:>6.2f} {c[1]:>6.2f} {c[2]:>6.2f}  | {a[0]:>6.3f} {a[1]:>6.3f} {a[2]:>6.3f}  | "
            f"{row['survival_rate']:>8.2f}  {marks}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
