"""``python -m training.evaluation.table LABEL=DIR/NAME ...``: the suite's figures (``training.evaluation.suite``
files ``DIR/NAME_eval_<case>.json``) as one markdown table, a column per policy and a row per case.

A case a policy has no file for (a teacher's Drake cases, a case added after its suite ran) shows as ``-``.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

from paloco_drake.cli import OneLineErrorParser
from training.evaluation.suite import CASE_NAMES


def _percent(value: float) -> str:
    return f"{100.0 * value:.0f} %"


def _walk(figures: dict) -> str:
    duty = ", ".join(f"{value:.2f}" for value in figures["duty_factor"])
    # Files written before the per-world figure have only the mean over all worlds.
    per_world = figures.get("mean_abs_world_yaw_rate")
    yaw = f"yaw {figures['mean_yaw_rate']:+.3f}" + ("" if per_world is None else f" (per world {per_world:.3f})")
    return (
        f"{_percent(figures['survival_rate'])}, {figures['mean_forward_velocity']:.3f} m/s, "
        f"{yaw}; slip {figures['mean_foot_slip_speed']:.3f}, "
        f"lowest {figures['lowest_trunk_height']:.3f} m; duty {duty}"
    )


def _impact(figures: dict) -> str:
    return (
        f"{_percent(figures['success_rate'])}; {figures['lateral_offset']:.2f} m, {figures['recovery_time']:.2f} s, "
        f"{figures['height_offset']:+.3f} m"
    )


def _mujoco_stairs(figures: dict) -> str:
    return f"{_percent(figures['reached_top_rate'])} top, {_percent(figures['survival_rate'])} upright"


def _drake_walk(figures: dict) -> str:
    trials = figures["per_trial"]
    upright = sum(not trial["fell"] for trial in trials)
    text = f"{upright}/{len(trials)} upright, {figures['mean_forward_velocity']:.2f} m/s"
    if "reached_top_rate" in figures:
        top = sum(trial["reached_top"] for trial in trials)
        text = f"{top}/{len(trials)} top, " + text
    return text


def cell_format(case: str) -> Callable[[dict], str]:
    if case.startswith("impact"):
        return _impact
    if case.startswith("mujoco_stairs"):
        return _mujoco_stairs
    if case.startswith("drake"):
        return _drake_walk
    return _walk


def suite_table(columns: list[tuple[str, Path]]) -> str:
    """The markdown table of `columns` ((label, DIR/NAME prefix)); rows only for cases some column has."""
    rows = []
    for case in CASE_NAMES:
        cells = []
        for _, prefix in columns:
            path = prefix.parent / f"{prefix.name}_eval_{case}.json"
            if not path.is_file():
                cells.append("-")
                continue
            try:
                cells.append(cell_format(case)(json.loads(path.read_text())))
            except (ValueError, KeyError, TypeError) as error:
                raise ValueError(f"{path}: not a suite case's figures ({type(error).__name__}: {error})") from None
        if any(cell != "-" for cell in cells):
            rows.append(f"| {case} | " + " | ".join(cells) + " |")
    header = "| case | " + " | ".join(label for label, _ in columns) + " |"
    rule = "|---" * (len(columns) + 1) + "|"
    return "\n".join([header, rule, *rows])


def main(argv: list[str] | None = None) -> int:
    parser = OneLineErrorParser(prog="python -m training.evaluation.table", description=__doc__.splitlines()[0])
    parser.add_argument("columns", nargs="+", metavar="LABEL=DIR/NAME", help="a column: its label and file prefix")
    arguments = parser.parse_args(argv)
    columns = []
    for column in arguments.columns:
        label, separator, prefix = column.partition("=")
        if not separator or not label or not prefix:
            parser.error(f"{column!r}: give a column as LABEL=DIR/NAME")
        if not any(Path(prefix).parent.glob(f"{Path(prefix).name}_eval_*.json")):
            parser.error(f"{column!r}: no {prefix}_eval_*.json files")
        columns.append((label, Path(prefix)))
    try:
        table = suite_table(columns)
    except ValueError as error:
        parser.error(str(error))
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
