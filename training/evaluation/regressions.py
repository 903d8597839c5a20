"""The behaviour regressions of a deployable policy in MuJoCo, and the ship criteria read from its suite's files.

Two kinds of check, both returning what is wrong (an empty list: it passes):
- short live runs (a few worlds, a few seconds): ``walking_failures`` of a 1 m/s walk, ``damped_walking_failures`` of
  the same walk on joints like a real Go1's, ``hit_failures`` of 16 lateral hits. ``tests/test_shipped_policies.py``
  holds every shipped policy to them (and shows each fails for broken policies);
- ``suite_failures``: the targets the shipped ``paloco`` was resolved against, read from the long runs of
  ``training.evaluation.suite`` (128 worlds x 20 s on damped joints; Drake's 5 cm stairs with the heading held).

``python -m training.evaluation.ship_check`` applies both to a candidate policy file before it ships.
"""

from __future__ import annotations

from pathlib import Path

import torch

from paloco_drake.scenarios import KICK_IMPULSE
from training.env.config import EnvConfig, load_env_config
from training.evaluation.protocols import (
    evaluate,
    evaluate_impacts,
    evaluation_env_config,
    impact_env_config,
    with_joint_losses,
)
from training.evaluation.suite import read_case_figures

WALK_COMMAND = (1.0, 0.0, 0.0)
"""m/s, m/s, rad/s."""
DAMPED_JOINT_DAMPING = 2.0
"""N m s/rad on every thigh and calf joint (abduction: the randomization's factor of it), as published Go1 models."""
DAMPED_JOINT_FRICTION = 0.2
"""N m of dry friction on every joint."""
HIT_IMPULSE = KICK_IMPULSE
"""N s, the paper's kick."""
MIN_HIT_SUCCESS_RATE = 0.8
"""Of 16 hits."""


def walk_config() -> EnvConfig:
    """16 worlds, 6 s at 1 m/s on flat ground under the cpu preset (seed 5)."""
    return evaluation_env_config(load_env_config("cpu"), num_envs=16, duration=6.0, command=WALK_COMMAND, seed=5)


def walk(policy: torch.nn.Module) -> dict:
    """The figures of ``walk_config``'s run, after 2 s."""
    return evaluate(policy, walk_config(), settle=2.0)


def walking_failures(figures: dict) -> list[str]:
    """What is wrong with a 1 m/s walk, judged over the whole window (empty: it walks). A NaN figure (no world
    left to measure) fails its bound, as every comparison with NaN is false."""
    checks = {
        "a world fell": figures["survival_rate"] == 1.0,
        "mean speed off 1 m/s": abs(figures["mean_forward_velocity"] - 1.0) < 0.2,
        "final-second speed off 1 m/s": abs(figures["final_second_forward_velocity"] - 1.0) < 0.2,
        "trunk below 0.30 m (crouch or collapse)": figures["lowest_trunk_height"] >= 0.30,
        "turns (|yaw rate| > 0.15 rad/s)": abs(figures["mean_yaw_rate"]) <= 0.15,
        "drifts sideways more than 2.5 m": figures["max_lateral_drift"] <= 2.5,
        "a foot's duty factor outside [0.25, 0.85]": all(0.25 <= duty <= 0.85 for duty in figures["duty_factor"]),
    }
    return [failure for failure, passed in checks.items() if not passed]


def walk_on_damped_joints(policy: torch.nn.Module) -> dict:
    """As ``walk``, on joints with damping and dry friction (the suite's flat_damping_2_friction_0_2 case)."""
    config = with_joint_losses(walk_config(), DAMPED_JOINT_DAMPING, DAMPED_JOINT_FRICTION)
    return evaluate(policy, config, settle=2.0)


def damped_walking_failures(figures: dict) -> list[str]:
    """What is wrong with a 1 m/s walk on damped joints (empty: it walks). The speed bound is below the 0.85 m/s
    target for `paloco` (a figure of the suite's 128 worlds over 20 s: ``suite_failures``) and above the 0.60 m/s the
    generation-1 policies made here; the upper bound allows the SEFA student's overshoot."""
    speed = figures["mean_forward_velocity"]
    checks = {
        "a world fell": figures["survival_rate"] == 1.0,
        "mean speed outside [0.70, 1.30] m/s": 0.70 <= speed <= 1.30,
        "final-second speed below 0.70 m/s": figures["final_second_forward_velocity"] >= 0.70,
        "trunk below 0.30 m (crouch or collapse)": figures["lowest_trunk_height"] >= 0.30,
        "turns (|yaw rate| > 0.15 rad/s)": abs(figures["mean_yaw_rate"]) <= 0.15,
    }
    return [failure for failure, passed in checks.items() if not passed]


def hits(policy: torch.nn.Module) -> dict:
    """16 lateral hits of ``HIT_IMPULSE`` at 1 m/s (the impact protocol, seed 7)."""
    config = impact_env_config(load_env_config("cpu"), trials=16, command=WALK_COMMAND, seed=7)
    return evaluate_impacts(policy, config, impulse=HIT_IMPULSE, seed=7, show_progress=False)


def hit_failures(figures: dict) -> list[str]:
    """What is wrong with the 16 hits (empty: it recovers)."""
    rate = figures["success_rate"]
    if rate >= MIN_HIT_SUCCESS_RATE:
        return []
    return [f"survived {rate:.2f} of the {HIT_IMPULSE} N s hits (at least {MIN_HIT_SUCCESS_RATE})"]


# The targets the shipped `paloco` was resolved against: survival >= 95 % and >= 0.85 m/s at 1 m/s on damped joints
# and >= 9 of 10 trials up Drake's 5 cm stairs (the damped-joints issue; the stairs as the policies README measures
# them, with the heading held), and >= 90 % of its flat speed on damped joints (the controlled replication's issue).
SUITE_CRITERIA_POLICIES = ("paloco",)
MIN_DAMPED_SURVIVAL = 0.95
MIN_DAMPED_SPEED = 0.85
"""m/s."""
MIN_DAMPED_SPEED_SHARE = 0.90
"""Of the flat-ground speed."""
MIN_STAIRS_TOP_RATE = 0.9
"""Drake, 10 trials up 10 steps of 5 cm with the heading held."""
SUITE_CASES = ("flat", "flat_damping_2_friction_0_2", "drake_stairs_5cm_heading")


SUITE_FIGURES = {
    "flat": ("mean_forward_velocity",),
    "flat_damping_2_friction_0_2": ("survival_rate", "mean_forward_velocity"),
    "drake_stairs_5cm_heading": ("hold_heading", "step_height", "trials", "reached_top_rate"),
}
"""The figures ``suite_failures`` reads from each of SUITE_CASES' files."""


class SuiteFilesError(ValueError):
    """The suite's files that ``suite_failures`` reads are missing, of another policy, or not as the suite writes
    them; the message names the file."""


def same_policy(recorded: str, given: str) -> bool:
    """Whether a suite file's ``policy`` (a shipped name or the file's path as the suite was given it) is `given`."""
    if recorded == given:
        return True
    recorded_path, given_path = Path(recorded), Path(given)
    return recorded_path.is_file() and given_path.is_file() and recorded_path.resolve() == given_path.resolve()


def read_suite_files(folder: Path, name: str, policy: str) -> dict[str, dict]:
    """The suite's figures of ``SUITE_CASES`` for `policy` (a name or file), written as ``name`` into `folder`
    (``<name>_eval_<case>.json``); SuiteFilesError before any figure is judged if a file is missing, is of another
    policy, or lacks a figure SUITE_FIGURES names."""
    suite = {}
    for case in SUITE_CASES:
        path = folder / f"{name}_eval_{case}.json"
        if not path.is_file():
            raise SuiteFilesError(
                f"{str(path)!r} does not exist (python -m training.evaluation.suite --policy POLICY --name {name} "
                f"--out {folder})"
            )
        try:
            figures = read_case_figures(path)
        except ValueError as error:
            raise SuiteFilesError(str(error)) from None
        if not same_policy(str(figures.get("policy")), policy):
            raise SuiteFilesError(f"{str(path)!r} holds the figures of {figures.get('policy')!r}, not of {policy!r}")
        missing = [key for key in SUITE_FIGURES[case] if key not in figures]
        if missing:
            raise SuiteFilesError(f"{str(path)!r} has no {', '.join(missing)}")
        suite[case] = figures
    stairs = suite["drake_stairs_5cm_heading"]
    if not (isinstance(stairs["trials"], int) and stairs["trials"] > 0):
        raise SuiteFilesError(f"{name}_eval_drake_stairs_5cm_heading.json: trials {stairs['trials']!r} is no count")
    if stairs["hold_heading"] is not True or stairs["step_height"] != 0.05:
        raise SuiteFilesError(f"{name}_eval_drake_stairs_5cm_heading.json is not of 5 cm stairs with the heading held")
    return suite


def _at_least(value, bound: float) -> bool:
    """A figure meets its bound; one the suite could not measure (null, NaN) or that is not a number does not."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and value >= bound


def _show(value, form: str) -> str:
    return format(value, form) if _at_least(value, float("-inf")) else str(value)


def suite_failures(suite: dict[str, dict]) -> list[str]:
    """What the suite's long runs say is short of the shipped `paloco`'s targets (empty: none). A figure the suite
    wrote as null (nothing left to measure) fails its bound."""
    flat, damped, stairs = (suite[case] for case in SUITE_CASES)
    failures = []
    survival = damped["survival_rate"]
    if not _at_least(survival, MIN_DAMPED_SURVIVAL):
        failures.append(f"damped joints: survival {_show(survival, '.2f')} (at least {MIN_DAMPED_SURVIVAL})")
    speed, flat_speed = damped["mean_forward_velocity"], flat["mean_forward_velocity"]
    if not _at_least(speed, MIN_DAMPED_SPEED):
        failures.append(f"damped joints: {_show(speed, '.3f')} m/s (at least {MIN_DAMPED_SPEED})")
    if not (_at_least(flat_speed, 1e-9) and _at_least(speed, MIN_DAMPED_SPEED_SHARE * flat_speed)):
        share = f"{speed / flat_speed:.1%}" if _at_least(flat_speed, 1e-9) and _at_least(speed, float("-inf")) else "-"
        failures.append(
            f"damped joints: {share} of the flat speed {_show(flat_speed, '.3f')} m/s "
            f"(at least {MIN_DAMPED_SPEED_SHARE:.0%})"
        )
    top = stairs["reached_top_rate"]
    if not _at_least(top, MIN_STAIRS_TOP_RATE):
        reached = f"{round(top * stairs['trials'])} of {stairs['trials']}" if _at_least(top, 0.0) else f"{top} of all"
        failures.append(f"Drake 5 cm stairs, heading held: {reached} at the top (at least {MIN_STAIRS_TOP_RATE:.0%})")
    return failures
