"""What differs between two hit records of the same trials (``training.evaluate --record``), e.g. a teacher intact
and with ``--blind force``: per time bin after the hit, the trials' mean lateral velocity along the push (trunk y,
signed so that the push is +), forward velocity, yaw rate, heading change, velocity along the push in the world,
and the share of trials outside RT's lateral band. Then, trial by trial (the records must hit the same trials at
the same times), what makes up the lateral offset: the displacement along the push in the world (along the line
fixed at the hit, as LO measures it) at 1 s and at the record's end, the sideways slide in the trunk's own frame (the
time integral of its y velocity along the push: the drift that a turn does not make) and the heading change at the
end, each with the paired difference second - first, its 95 % t interval and p (scipy.stats.ttest_rel) over the
trials neither record fell in; and, per record, how LO (per_trial of the evaluation's JSON beside the record, if
given with --json) follows the heading change: Pearson's r and LO = a + b heading.

    python experiments/from_scratch_recipe/compare_hit_records.py INTACT.npz BLINDED.npz [--bin 0.1] [--until 1.5]
        [--json INTACT.json BLINDED.json]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from scipy import stats

from paloco_drake.metrics import RecoveryTolerances, centred_moving_average


def traces(path: str) -> dict[str, np.ndarray]:
    record = dict(np.load(path, allow_pickle=False))
    time = record["time_from_hit_s"]
    valid = ~record["fallen"]
    v_WB_B = np.where(valid[..., None], record["v_WB_B"], np.nan)
    # The push's sign in the trunk frame: the applied force's y over the first pulse row, rotated into the trunk
    # frame by the record's own force observation (the newest F_t entry, trunk frame, noisy but 160 N against 2 N).
    hit_row = int(np.argmax(time >= 0.0))
    sign = np.sign(record["force_observation_B"][:, hit_row, 1])
    sign[sign == 0] = 1.0
    dt = float(record["dt"])
    tolerances = RecoveryTolerances()
    lateral = v_WB_B[..., 1] * sign[:, None]
    before = time < 0.0
    reference = np.nanmean(lateral[:, before][:, -int(round(tolerances.reference_window / dt)) :], axis=1)
    smooth = centred_moving_average(np.nan_to_num(lateral.T), int(round(tolerances.smoothing / dt))).T
    outside = np.abs(smooth - reference[:, None]) > tolerances.lateral_velocity
    # The heading's change since the hit (push-signed: + turns the way the push goes) and, with it, the velocity
    # along the push's direction fixed in the world at the hit (which RT's trunk-frame criterion does not watch).
    yaw_rate = np.where(valid, record["yaw_rate"] * sign[:, None], 0.0)
    heading = np.cumsum(np.where(time[None, :] >= 0.0, yaw_rate, 0.0), axis=1) * dt
    along_push_W = v_WB_B[..., 0] * np.sin(heading) + lateral * np.cos(heading)
    return {
        "time": time,
        "lateral": lateral,
        "forward": v_WB_B[..., 0],
        "yaw_rate": np.where(valid, record["yaw_rate"] * sign[:, None], np.nan),
        "outside_band": np.where(valid, outside, np.nan),
        "heading_change": np.where(valid, heading, np.nan),
        "along_push_W": along_push_W,
    }


def displacement(trace: dict[str, np.ndarray], name: str, until: float) -> np.ndarray:
    """m, per trial; the time integral of trace[name] (a velocity) from the hit to `until` s after it (nan for a
    trial that fell before then)."""
    time = trace["time"]
    rows = (time >= 0.0) & (time < until)
    return np.sum(trace[name][:, rows], axis=1) * float(time[1] - time[0])


def offset_parts(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(label, first's per-trial values, second's) of the parts of the lateral offset."""
    end = float(a["time"][-1]) + 1e-9
    parts = [
        ("world offset along the push at 1 s (m)", "along_push_W", 1.0),
        (f"world offset along the push at {end:.1f} s (m)", "along_push_W", end),
        (f"sideways slide in the trunk frame to {end:.1f} s (m)", "lateral", end),
    ]
    rows = [(label, displacement(a, name, until), displacement(b, name, until)) for label, name, until in parts]
    heading = (f"heading change at {end:.1f} s (rad)", a["heading_change"][:, -1], b["heading_change"][:, -1])
    return [*rows, heading]


def lateral_offsets(evaluation_json: str) -> np.ndarray:
    """m, per trial; LO of each trial of an impact evaluation's JSON line (nan for a fall)."""
    lines = [line for line in open(evaluation_json).read().splitlines() if line.strip()]
    trials = json.loads(lines[-1])["per_trial"]
    return np.array([trial["lateral_offset"] if trial["success"] else np.nan for trial in trials], dtype=float)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first")
    parser.add_argument("second")
    parser.add_argument("--bin", type=float, default=0.1, help="s")
    parser.add_argument("--until", type=float, default=1.5, help="s after the hit")
    parser.add_argument("--json", nargs=2, metavar=("FIRST.json", "SECOND.json"), help="their evaluations' JSON lines")
    arguments = parser.parse_args()
    hit_times = [np.load(path)["hit_time_s"] for path in (arguments.first, arguments.second)]
    if hit_times[0].shape != hit_times[1].shape or not np.allclose(*hit_times):
        sys.exit("error: the records do not hit the same trials at the same times (not the same seed and trials)")
    a, b = traces(arguments.first), traces(arguments.second)
    time = a["time"]
    columns = {
        "lateral": "trunk v_y along push (m/s)",
        "forward": "v_x (m/s)",
        "yaw_rate": "yaw rate (rad/s)",
        "heading_change": "heading change (rad)",
        "along_push_W": "world v along push (m/s)",
        "outside_band": "outside RT band",
    }
    print("bin (s) | " + " | ".join(f"{label}: first, second" for label in columns.values()))
    bins = np.arange(0.0, arguments.until - 1e-9, arguments.bin)
    for start in bins:
        rows = (time >= start) & (time < start + arguments.bin)
        cells = [f"{np.nanmean(a[name][:, rows]):+.3f}, {np.nanmean(b[name][:, rows]):+.3f}" for name in columns]
        print(f"{start:3.1f}-{start + arguments.bin:3.1f} | " + " | ".join(cells))
    print("\nper trial, second - first over the trials neither fell in:")
    for label, first, second in offset_parts(a, b):
        kept = np.isfinite(first) & np.isfinite(second)
        test = stats.ttest_rel(second[kept], first[kept])
        interval = test.confidence_interval(0.95)
        difference = np.mean(second[kept] - first[kept])
        print(
            f"{label}: {first[kept].mean():.3f} -> {second[kept].mean():.3f}, {difference:+.3f} "
            f"[{interval.low:+.3f}, {interval.high:+.3f}], p {test.pvalue:.2g}, n {int(kept.sum())}"
        )
    if arguments.json:
        for name, trace, evaluation in zip(("first", "second"), (a, b), arguments.json):
            lateral_offset = lateral_offsets(evaluation)
            heading = offset_parts(trace, trace)[3][1]
            kept = np.isfinite(lateral_offset) & np.isfinite(heading)
            slope, intercept = np.polyfit(heading[kept], lateral_offset[kept], 1)
            r = np.corrcoef(heading[kept], lateral_offset[kept])[0, 1]
            print(
                f"{name}: LO {lateral_offset[kept].mean():.3f} m follows the heading change with r {r:+.2f}: "
                f"LO = {intercept:.2f} m + {slope:.2f} m/rad x heading"
            )


if __name__ == "__main__":
    main()
