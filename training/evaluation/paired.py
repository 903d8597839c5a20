"""Two impact evaluations of the same trials compared trial by trial:

``python -m training.evaluation.paired A.json B.json``

A and B are ``training.evaluate --lateral-impulse ... --json`` lines made with the same seed, trial count, impulse
and command (e.g. a teacher intact and with ``--blind force``): their trial k is the same world, hit at the same time,
so B - A per trial removes the spread between trials. For LO and RT (and LO's parts, the sideways slide in the trunk
frame and the heading change, where both files hold them) it prints the mean difference B - A, its 95 %
t interval and the paired t-test's p (``scipy.stats.ttest_rel``) over the trials that both runs survived (a fall has
no recovery to measure), and each run's success rate; ``--json`` prints the same as one JSON line.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from paloco_drake.cli import OneLineErrorParser
from paloco_drake.metrics import LATERAL_OFFSET_PARTS

PAIRED_FIGURES = ("lateral_offset", "recovery_time")
LATER_FIGURES = LATERAL_OFFSET_PARTS
"""LO's parts (paloco_drake.metrics.impact_trial_metrics), compared too where both evaluations hold them (files
written before they were measured do not)."""
MATCHED_FIELDS = ("trials", "lateral_impulse", "command")


class PairingError(ValueError):
    """Two evaluations that are not of the same trials."""


def read_impact_evaluation(path: Path) -> dict:
    try:
        figures = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise PairingError(f"{str(path)!r}: not a readable JSON evaluation ({error})") from None
    if not isinstance(figures, dict) or "per_trial" not in figures:
        raise PairingError(f"{str(path)!r}: not an impact evaluation (no per_trial figures)")
    trials = figures["per_trial"]
    needed = ("hit_time", "success", *PAIRED_FIGURES)
    if "success_rate" not in figures or not isinstance(trials, list):
        raise PairingError(f"{str(path)!r}: not an impact evaluation (no success_rate, or per_trial is not a list)")
    for k, trial in enumerate(trials):
        missing = [name for name in needed if not isinstance(trial, dict) or name not in trial]
        if missing:
            raise PairingError(f"{str(path)!r}: per_trial[{k}] lacks {', '.join(missing)}")
    return figures


def compared_figures(first: dict, second: dict) -> tuple[str, ...]:
    """PAIRED_FIGURES, and those of LATER_FIGURES that every trial of both evaluations holds."""
    trials = [*first["per_trial"], *second["per_trial"]]
    return PAIRED_FIGURES + tuple(name for name in LATER_FIGURES if all(name in trial for trial in trials))


def paired_differences(first: dict, second: dict) -> dict:
    """Per figure of PAIRED_FIGURES: mean of second - first over the trials both survived, its 95 % t interval,
    the paired t-test's p, and the count; plus each run's success rate."""
    for field in MATCHED_FIELDS:
        if first.get(field) != second.get(field):
            raise PairingError(f"the evaluations differ in {field} ({first.get(field)} and {second.get(field)})")
    first_trials, second_trials = first["per_trial"], second["per_trial"]
    hits = [(a["hit_time"], b["hit_time"]) for a, b in zip(first_trials, second_trials)]
    if any(not math.isclose(a, b) for a, b in hits):
        raise PairingError("the evaluations hit their trials at different times: not the same seed")
    both = [k for k, (a, b) in enumerate(zip(first_trials, second_trials)) if a["success"] and b["success"]]
    result = {
        "trials": len(first_trials),
        "both_succeeded": len(both),
        "success_rate": [float(first["success_rate"]), float(second["success_rate"])],
    }
    for name in compared_figures(first, second):
        a = np.array([first_trials[k][name] for k in both], dtype=float)
        b = np.array([second_trials[k][name] for k in both], dtype=float)
        finite = np.isfinite(a) & np.isfinite(b)
        a, b = a[finite], b[finite]
        entry = {
            "first_mean": None,
            "second_mean": None,
            "difference": None,
            "interval": None,
            "p": None,
            "n": int(a.size),
        }
        if a.size >= 2:
            difference = b - a
            entry.update(first_mean=float(a.mean()), second_mean=float(b.mean()), difference=float(difference.mean()))
            if np.ptp(difference) <= 1e-9 * max(1.0, float(np.abs(difference).max())):
                # Every trial moved by the same amount (to rounding): no spread, so no t interval or p (the t
                # statistic is not defined); the interval is that one difference.
                entry.update(interval=[float(difference.mean())] * 2, p=None)
            else:
                test = stats.ttest_rel(b, a)
                interval = test.confidence_interval(0.95)
                entry.update(interval=[float(interval.low), float(interval.high)], p=float(test.pvalue))
        result[name] = entry
    return result


def main(argv: list[str] | None = None) -> int:
    parser = OneLineErrorParser(prog="python -m training.evaluation.paired", description=__doc__.splitlines()[0])
    parser.add_argument("first", type=Path, help="impact evaluation A (JSON line)")
    parser.add_argument("second", type=Path, help="impact evaluation B of the same trials")
    parser.add_argument("--json", action="store_true")
    arguments = parser.parse_args(argv)
    try:
        first_figures = read_impact_evaluation(arguments.first)
        second_figures = read_impact_evaluation(arguments.second)
        result = paired_differences(first_figures, second_figures)
    except PairingError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if arguments.json:
        print(json.dumps(result))
        return 0
    print(
        f"{result['trials']} trials, {result['both_succeeded']} survived in both; SR {result['success_rate'][0]:.2f} "
        f"and {result['success_rate'][1]:.2f}"
    )
    for name in compared_figures(first_figures, second_figures):
        entry = result[name]
        if entry["difference"] is None:
            print(f"{name}: too few trials survived in both")
            continue
        low, high = entry["interval"]
        p = "n/a" if entry["p"] is None else f"{entry['p']:.3g}"
        print(
            f"{name}: {entry['first_mean']:.3f} -> {entry['second_mean']:.3f}, B - A {entry['difference']:+.3f} "
            f"[{low:+.3f}, {high:+.3f}] (95 %), p {p}, n {entry['n']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
