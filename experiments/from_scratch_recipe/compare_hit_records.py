"""What differs between two hit records of the same trials (``training.evaluate --record``), e.g. a teacher intact
and with ``--blind force``: per time bin after the hit, the trials' mean lateral velocity along the push (trunk y,
signed so that the push is +), forward velocity, yaw rate, heading change, velocity along the push in the world,
and the share of trials outside RT's lateral band.

    python experiments/from_scratch_recipe/compare_hit_records.py INTACT.npz BLINDED.npz [--bin 0.1] [--until 1.5]
"""

from __future__ import annotations

import argparse

import numpy as np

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first")
    parser.add_argument("second")
    parser.add_argument("--bin", type=float, default=0.1, help="s")
    parser.add_argument("--until", type=float, default=1.5, help="s after the hit")
    arguments = parser.parse_args()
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


if __name__ == "__main__":
    main()
