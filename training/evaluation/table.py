"""``python -m training.evaluation.table [--case CASE] LABEL=DIR/NAME ...``: the suite's figures
(``training.evaluation.suite`` files ``DIR/NAME_eval_<case>.json``) as one markdown table, a column per policy and
a row per case, or with ``--case`` a row per figure of that one case (the gait or impact table of a README).

A case a policy has no file for (a teacher's Drake cases, a case added after its suite ran) shows as ``-``, and so
does, in a ``--case`` table, a figure a file predates.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

from paloco_drake.cli import OneLineErrorParser
from training.evaluation.suite import CASE_NAMES, read_case_figures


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


def _command_range(figures: dict) -> str:
    return (
        f"{figures['commands_followed']} of {figures['commands']} within {_percent(figures['tolerance'])} "
        f"(ratios {figures['lowest_ratio']:.2f}-{figures['highest_ratio']:.2f})"
    )


def _outside(figures: dict) -> str:
    """The commands some component of which is not followed: the command and what was achieved of it."""

    def triple(values, form: str) -> str:
        return "(" + ", ".join(format(value, form) for value in values) + ")"

    missed = [row for row in figures["per_command"] if row["survival_rate"] < 1.0 or not all(row["within"].values())]
    return "; ".join(f"{triple(row['command'], 'g')} -> {triple(row['achieved'], '.2f')}" for row in missed) or "none"


def _drake_walk(figures: dict) -> str:
    text = f"{_drake_upright(figures)} upright, {figures['mean_forward_velocity']:.2f} m/s"
    if "reached_top_rate" in figures:
        text = f"{_drake_at_top(figures)} top, " + text
    return text


def _drake_at_top(figures: dict) -> str:
    trials = figures["per_trial"]
    return f"{sum(trial['reached_top'] for trial in trials)}/{len(trials)}"


def _drake_upright(figures: dict) -> str:
    trials = figures["per_trial"]
    return f"{sum(not trial['fell'] for trial in trials)}/{len(trials)}"


def _figure(key: str, form: str) -> Callable[[dict], str]:
    def cell(figures: dict) -> str:
        value = figures[key]
        # A suite writes a figure it could not measure (no trial recovered, no world left) as null.
        return "-" if value is None or value != value else format(value, form)

    return cell


# A case's figures as rows: (row label, what makes the cell from the case's file).
_WALK_ROWS: tuple[tuple[str, Callable[[dict], str]], ...] = (
    ("survival", lambda figures: _percent(figures["survival_rate"])),
    ("forward velocity (m/s)", _figure("mean_forward_velocity", ".3f")),
    ("lateral velocity (m/s)", _figure("mean_lateral_velocity", "+.3f")),
    ("yaw rate (rad/s)", _figure("mean_yaw_rate", "+.3f")),
    ("yaw rate per world, mean of abs (rad/s)", _figure("mean_abs_world_yaw_rate", ".3f")),
    ("mean trunk height (m)", _figure("mean_trunk_height", ".3f")),
    ("lowest trunk height (m)", _figure("lowest_trunk_height", ".3f")),
    ("foot slip (m/s)", _figure("mean_foot_slip_speed", ".3f")),
    ("duty FR, FL, RR, RL", lambda figures: ", ".join(f"{value:.2f}" for value in figures["duty_factor"])),
)
_IMPACT_ROWS = (
    ("SR", lambda figures: _percent(figures["success_rate"])),
    ("LO (m)", _figure("lateral_offset", ".2f")),
    ("RT (s)", _figure("recovery_time", ".2f")),
    ("HO (m)", _figure("height_offset", "+.3f")),
)
_MUJOCO_STAIRS_ROWS = (
    ("reached the top", lambda figures: _percent(figures["reached_top_rate"])),
    ("upright", lambda figures: _percent(figures["survival_rate"])),
)
_COMMAND_RANGE_ROWS = (
    ("commands followed", lambda figures: f"{figures['commands_followed']} of {figures['commands']}"),
    ("tolerance", lambda figures: _percent(figures["tolerance"])),
    ("lowest ratio", _figure("lowest_ratio", ".2f")),
    ("highest ratio", _figure("highest_ratio", ".2f")),
    ("not followed: command -> achieved (vx, vy, wz)", _outside),
)
_DRAKE_ROWS = (
    ("reached the top", _drake_at_top),
    ("upright", _drake_upright),
    ("forward velocity (m/s)", _figure("mean_forward_velocity", ".2f")),
)


def _case_kind(case: str) -> str:
    for kind in ("impact", "mujoco_stairs", "drake", "command_range"):
        if case.startswith(kind):
            return kind
    return "walk"


_CELLS: dict[str, Callable[[dict], str]] = {
    "impact": _impact,
    "mujoco_stairs": _mujoco_stairs,
    "drake": _drake_walk,
    "command_range": _command_range,
    "walk": _walk,
}
_ROWS = {
    "impact": _IMPACT_ROWS,
    "mujoco_stairs": _MUJOCO_STAIRS_ROWS,
    "drake": _DRAKE_ROWS,
    "command_range": _COMMAND_RANGE_ROWS,
    "walk": _WALK_ROWS,
}


def cell_format(case: str) -> Callable[[dict], str]:
    """A case's figures as one cell of the table a row per case."""
    return _CELLS[_case_kind(case)]


def case_rows(case: str) -> tuple[tuple[str, Callable[[dict], str]], ...]:
    """A case's figures as rows of its own table: (row label, what makes the cell from the case's file)."""
    return _ROWS[_case_kind(case)]


def _markdown(corner: str, columns: list[tuple[str, Path]], rows: list[str]) -> str:
    header = f"| {corner} | " + " | ".join(label for label, _ in columns) + " |"
    rule = "|---" * (len(columns) + 1) + "|"
    return "\n".join([header, rule, *rows])


def _read_case(prefix: Path, case: str) -> dict | None:
    path = prefix.parent / f"{prefix.name}_eval_{case}.json"
    if not path.is_file():
        return None
    return read_case_figures(path)


def case_table(case: str, columns: list[tuple[str, Path]]) -> str:
    """The markdown table of one case for `columns`: a row per figure, ``-`` where a file or a figure is missing."""
    files = [_read_case(prefix, case) for _, prefix in columns]
    rows = []
    for label, cell in case_rows(case):
        cells = []
        for figures in files:
            try:
                cells.append("-" if figures is None else cell(figures))
            except KeyError:
                cells.append("-")  # a file written before this figure existed
            except (ValueError, TypeError) as error:
                raise ValueError(f"{case}: {label}: not a suite case's figures ({error})") from None
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return _markdown(case, columns, rows)


def suite_table(columns: list[tuple[str, Path]]) -> str:
    """The markdown table of `columns` ((label, DIR/NAME prefix)); rows only for cases some column has."""
    rows = []
    for case in CASE_NAMES:
        cells = []
        for _, prefix in columns:
            figures = _read_case(prefix, case)
            try:
                cells.append("-" if figures is None else cell_format(case)(figures))
            except (ValueError, KeyError, TypeError) as error:
                path = prefix.parent / f"{prefix.name}_eval_{case}.json"
                raise ValueError(f"{path}: not a suite case's figures ({type(error).__name__}: {error})") from None
        if any(cell != "-" for cell in cells):
            rows.append(f"| {case} | " + " | ".join(cells) + " |")
    return _markdown("case", columns, rows)


def main(argv: list[str] | None = None) -> int:
    parser = OneLineErrorParser(prog="python -m training.evaluation.table", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--case", choices=CASE_NAMES, metavar="CASE", help="one case, a row per figure (default: a row per case)"
    )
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
    if arguments.case is not None and not any(
        (prefix.parent / f"{prefix.name}_eval_{arguments.case}.json").is_file() for _, prefix in columns
    ):
        parser.error(f"--case {arguments.case}: no column has a file for it")
    try:
        table = suite_table(columns) if arguments.case is None else case_table(arguments.case, columns)
    except ValueError as error:
        parser.error(str(error))
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
