"""Where a policy stalls on Drake's stairs: per trial of the suite's drake_stairs_<H>cm_heading case (the same trials:
``paloco_drake.evaluate``'s hit times at seed 1), the time the upright trunk spends over each 0.3 m tread, from the
tread before the first riser to the last step.

    PYTHONPATH=. python experiments/stairs_sim_to_sim/tread_times.py POLICY [--trials 5] [--step-height 0.05]

One JSON line per trial: its start shift, whether and where (trunk x, m) it fell, and the seconds per tread. A
steady 0.75 m/s walk spends ~0.4 s on each.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from stairs_trials import stairs_trials


def main(argv: list[str] | None = None) -> int:
    policy_name, policy, protocol, shifts = stairs_trials(__doc__.splitlines()[0], argv)
    from paloco_drake.evaluate import SAMPLE_PERIOD, STAIR_COUNT, STAIR_START_X, STAIR_TREAD, trial_scenario
    from paloco_drake.evaluation import build_evaluation_diagram, run_scenario

    for shift in shifts:
        scenario = trial_scenario(protocol, float(shift))
        log = run_scenario(build_evaluation_diagram(scenario, policy, log_period=SAMPLE_PERIOD), scenario)
        x, upright = log.p_WB[:, 0], ~log.fallen
        edges = STAIR_START_X + STAIR_TREAD * np.arange(-1, STAIR_COUNT + 1)
        per_tread = [
            round(float(((x >= lo) & (x < hi) & upright).sum() * SAMPLE_PERIOD), 2) for lo, hi in zip(edges, edges[1:])
        ]
        fell = bool(log.fallen.any())
        record = {
            "policy": policy_name,
            "start_shift_s": float(shift),
            "fell": fell,
            "fell_at_x": round(float(x[np.argmax(log.fallen)]), 2) if fell else None,
            "tread_start_x": [round(float(edge), 2) for edge in edges[:-1]],
            "seconds_per_tread": per_tread,
        }
        print(json.dumps(record), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
