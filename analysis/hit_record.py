"""A hit record's figure and numbers: ``python -m analysis.hit_record FILE.npz --out DIR``.

FILE is what ``python -m training.evaluate ... --record FILE.npz`` wrote (``training.evaluation.hit_record`` lists
its arrays). Writes DIR/<name>.png: on top the force input (F_t's newest entry, trunk frame) and the applied force,
then the trunk's lateral velocity and yaw rate, then one panel per latent group with each latent's change from its
pre-hit value (a group of more than three entries: the Euclidean norm of the change), the teacher's solid and the
student's estimate dashed, and a residual's correction size; every curve the mean over the trials with a band of
one standard deviation. DIR/<name>_summary.csv holds the table this prints, per latent group and source:

- peak change: the largest |l_k(t) - l_k before| over the group's entries k and the AFTER_WINDOW_S after the hit,
  trial by trial, then the mean over the trials (the definition of the Drake kick figure, analysis/paper/kick.py);
- spread before: the largest standard deviation of an entry over the RECORD_BEFORE_S before the hit (what the gait
  alone moves it by), mean over the trials;
- correlation with the teacher (a student's estimate): Pearson's r of each entry with the teacher's over the
  AFTER_WINDOW_S after the hit, mean over entries and trials (an entry the teacher or student holds constant has none).

A trial's rows from its fall on are left out of everything.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np

AFTER_WINDOW_S = 1.5
"""s after the hit over which peak changes and correlations are taken (as the Drake kick figure's)."""
PLOTTED_ENTRIES = 3
"""A latent group of at most this many entries is drawn entry by entry; a wider one as the norm of its change."""


def _valid_rows(record: dict) -> np.ndarray:
    """(K, S) rows that are of the trial (not after its fall)."""
    return ~record["fallen"].astype(bool)


def latent_change(record: dict, source: str, group: str) -> np.ndarray:
    """(K, S, n) the change of a latent from its mean over the trial's rows before the hit; NaN after a fall."""
    latent = record[f"{source}_latent_{group}"].astype(float)
    valid = _valid_rows(record)
    latent = np.where(valid[..., None], latent, np.nan)
    before = record["time_from_hit_s"] < 0.0
    return latent - np.nanmean(latent[:, before], axis=1, keepdims=True)


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's r of two series over their rows where both are finite; NaN if either is constant there."""
    finite = np.isfinite(a) & np.isfinite(b)
    if finite.sum() < 3:
        return math.nan
    a, b = a[finite] - a[finite].mean(), b[finite] - b[finite].mean()
    a_squares, b_squares = float(np.sum(a * a)), float(np.sum(b * b))
    # float32 latents that do not move leave rounding residue, not a signal.
    if min(a_squares, b_squares) <= 1e-12 * finite.sum():
        return math.nan
    return float(np.sum(a * b) / math.sqrt(a_squares * b_squares))


def _nanmean(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.mean(values[np.isfinite(values)])) if np.isfinite(values).any() else math.nan


def hit_figures(record: dict, after_window: float = AFTER_WINDOW_S) -> list[dict]:
    """The table's rows (module docstring): one per latent group and source."""
    time = record["time_from_hit_s"]
    before = time < 0.0
    after = (time >= 0.0) & (time < after_window)
    rows = []
    for group in record["latent_groups"]:
        for source in record["latent_sources"]:
            change = latent_change(record, source, group)
            latent = record[f"{source}_latent_{group}"].astype(float)
            latent = np.where(_valid_rows(record)[..., None], latent, np.nan)
            peak = [
                np.nanmax(np.abs(trial[after])) if np.isfinite(trial[after]).any() else math.nan for trial in change
            ]
            spread = np.nanmax(np.nanstd(latent[:, before], axis=1), axis=-1)
            row = {
                "group": group,
                "source": source,
                "entries": latent.shape[-1],
                "peak_change": _nanmean(peak),
                "spread_before": _nanmean(spread),
                "correlation_with_teacher": math.nan,
            }
            if source == "student" and "teacher" in record["latent_sources"]:
                teacher = record[f"teacher_latent_{group}"].astype(float)
                row["correlation_with_teacher"] = _nanmean(
                    [
                        _correlation(latent[k, after, entry], teacher[k, after, entry])
                        for k in range(latent.shape[0])
                        for entry in range(latent.shape[-1])
                    ]
                )
            rows.append(row)
    return rows


def _band(axis, time: np.ndarray, values: np.ndarray, label: str, color, linestyle: str = "-") -> None:
    """values (K, S): the mean over trials and a band of one standard deviation."""
    with np.errstate(invalid="ignore"):
        mean, spread = np.nanmean(values, axis=0), np.nanstd(values, axis=0)
    axis.plot(time, mean, color=color, ls=linestyle, lw=1.2, label=label)
    axis.fill_between(time, mean - spread, mean + spread, color=color, alpha=0.15, lw=0)


def draw(record: dict, path: Path, after_window: float = AFTER_WINDOW_S) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time = record["time_from_hit_s"]
    valid = _valid_rows(record)
    groups = list(record["latent_groups"])
    has_residual = "residual_correction" in record
    rows = 2 + len(groups) + int(has_residual)
    figure, axes = plt.subplots(rows, 1, figsize=(9, 2.4 * rows), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    def masked(values: np.ndarray) -> np.ndarray:
        return np.where(valid, values, np.nan)

    force = record["force_observation_B"]
    applied = np.linalg.norm(record["applied_force_W"], axis=-1)
    axes[0].plot(time, np.nanmean(masked(applied), axis=0), color="0.6", lw=3.0, label="|applied force|")
    for k, axis_name in enumerate("xyz"):
        _band(axes[0], time, masked(force[..., k]), f"F_t newest, trunk {axis_name}", colors[k])
    axes[0].set_ylabel("force input (N)")
    axes[0].legend(fontsize=7, ncol=2)
    blind = f", --blind {record['blind']}" if record["blind"] else ""
    teacher = f" (teacher {record['teacher']})" if record["teacher"] else ""
    hit = (
        f"{record['impulse_ns']:g} N s lateral impulse"
        if record["protocol"] == "lateral_impulse"
        else f"{record['force_N']:g} N constant force from t = 0"
    )
    axes[0].set_title(f"{record['policy']}{teacher}{blind}: {hit}, {force.shape[0]} trials, mean and 1 std")
    _band(axes[1], time, masked(record["v_WB_B"][..., 1]), "v_WB_B y (m/s)", colors[0])
    _band(axes[1], time, masked(record["yaw_rate"]), "yaw rate (rad/s)", colors[1])
    axes[1].set_ylabel("trunk")
    axes[1].legend(fontsize=7)
    for row, group in enumerate(groups, start=2):
        axis = axes[row]
        for source in record["latent_sources"]:
            change = latent_change(record, source, group)
            style = "-" if source == "teacher" else "--"
            if change.shape[-1] <= PLOTTED_ENTRIES:
                for entry in range(change.shape[-1]):
                    _band(axis, time, change[..., entry], f"{source} {group}[{entry}]", colors[entry], style)
            else:
                _band(axis, time, np.linalg.norm(change, axis=-1), f"{source} |change|", colors[0], style)
        axis.set_ylabel(f"{group} latent change")
        axis.legend(fontsize=7, ncol=2)
    if has_residual:
        _band(axes[-1], time, masked(record["residual_correction"]), "|residual correction|", colors[0])
        axes[-1].set_ylabel("residual (action units)")
    for axis in axes:
        axis.axvspan(0.0, record["pulse_duration_s"], color="0.85", zorder=0)
        axis.axvline(after_window, color="k", lw=0.6, ls=":")
        axis.grid(alpha=0.3)
    axes[-1].set_xlabel("time from the hit (s)")
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(figure)


def summary_lines(record: dict, rows: list[dict], after_window: float = AFTER_WINDOW_S) -> list[str]:
    time = record["time_from_hit_s"]
    valid = _valid_rows(record)
    fell = int((~valid[:, -1]).sum())
    pulse = (time >= 0.0) & (time < record["pulse_duration_s"])
    force = np.linalg.norm(record["force_observation_B"][:, pulse], axis=-1)
    hit = (
        f"lateral impulse {record['impulse_ns']:g} N s"
        if record["protocol"] == "lateral_impulse"
        else f"constant force {record['force_N']:g} N"
    )
    teacher = f", teacher {record['teacher']}" if record["teacher"] else ""
    blind = f", --blind {record['blind']}" if record["blind"] else ""
    lines = [
        f"{record['policy']}{teacher}{blind}: {hit}, {force.shape[0]} trials ({fell} fell), seed {int(record['seed'])}",
        f"force input |F_t newest| over the hit's first {record['pulse_duration_s']:g} s: mean {np.mean(force):.1f} N "
        f"(applied {record['force_N']:g} N)",
        f"{'group':<8}  {'source':<7}  {'peak change':>11}  {'spread before':>13}  "
        f"{'corr with teacher':>17}   (over {after_window:g} s after the hit)",
    ]
    for row in rows:
        correlation = row["correlation_with_teacher"]
        lines.append(
            f"{row['group']:<8}  {row['source']:<7}  {row['peak_change']:>11.3f}  {row['spread_before']:>13.3f}  "
            f"{'' if math.isnan(correlation) else f'{correlation:.3f}':>17}"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    from paloco_drake.cli import OneLineErrorParser, finite_float, output_folder_problem
    from training.evaluation.hit_record import HitRecordError, load_hit_record

    parser = OneLineErrorParser(prog="python -m analysis.hit_record", description=__doc__.splitlines()[0])
    parser.add_argument("record", type=Path, help="a .npz file from training.evaluate --record")
    parser.add_argument("--out", type=Path, required=True, help="folder for the figure and the summary CSV")
    parser.add_argument(
        "--after", type=finite_float, default=AFTER_WINDOW_S, help="s after the hit for peak changes, correlations"
    )
    arguments = parser.parse_args(argv)
    if not arguments.after > 0.0:
        parser.error(f"--after must be > 0, got {arguments.after:g}")
    problem = output_folder_problem(arguments.out)
    if problem is not None:
        parser.error(problem)
    try:
        record = load_hit_record(arguments.record)
    except HitRecordError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if not (record["time_from_hit_s"] < 0.0).any():
        print(f"error: {str(arguments.record)!r} has no rows before the hit to measure changes from", file=sys.stderr)
        return 2
    rows = hit_figures(record, arguments.after)
    name = arguments.record.stem
    arguments.out.mkdir(parents=True, exist_ok=True)
    draw(record, arguments.out / f"{name}.png", arguments.after)
    with open(arguments.out / f"{name}_summary.csv", "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print("\n".join(summary_lines(record, rows, arguments.after)))
    print(f"wrote {arguments.out / f'{name}.png'} and {arguments.out / f'{name}_summary.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
