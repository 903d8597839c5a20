"""Where a policy stalls on Drake's stairs: per trial of the suite's drake_stairs_<H>cm_heading case (the same trials:
``paloco_drake.evaluate``'s hit times at seed 1), the time the upright trunk spends over each 0.3 m tread, from the
tread before the first riser to the last step.

    PYTHONPATH=. python experiments/stairs_sim_to_sim/tread_times.py POLICY [--trials 5] [--step-height 0.05]

One JSON line per trial: its start shift, whether and where (trunk x, m) it fell, and the seconds per tread. A
steady 0.75 m/s walk spends ~0.4 s on each.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy")
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--step-height", type=float, default=0.05)
    arguments = parser.parse_args(argv)
    import torch

    from paloco_drake.evaluate import (
        SAMPLE_PERIOD,
        STAIR_COUNT,
        STAIR_START_X,
        STAIR_TREAD,
        Protocol,
        hit_times,
        trial_scenario,
    )
    from paloco_drake.evaluation import build_evaluation_diagram, run_scenario
    from paloco_drake.policies import load_policy

    torch.set_num_threads(1)
    policy = load_policy(arguments.policy)
    protocol = Protocol("walk", terrain="stairs", step_height=arguments.step_height, hold_heading=True)
    for shift in hit_times(protocol, arguments.trials, seed=1):
        scenario = trial_scenario(protocol, float(shift))
        log = run_scenario(build_evaluation_diagram(scenario, policy, log_period=SAMPLE_PERIOD), scenario)
        x, upright = log.p_WB[:, 0], ~log.fallen
        edges = STAIR_START_X + STAIR_TREAD * np.arange(-1, STAIR_COUNT + 1)
        per_tread = [
            round(float(((x >= lo) & (x < hi) & upright).sum() * SAMPLE_PERIOD), 2) for lo, hi in zip(edges, edges[1:])
        ]
        fell = bool(log.fallen.any())
        record = {
            "policy": arguments.policy,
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
