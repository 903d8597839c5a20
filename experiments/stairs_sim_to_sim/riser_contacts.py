"""What of the robot touches the risers of Drake's stairs: per trial of the suite's drake_stairs_<H>cm_heading case
(``paloco_drake.evaluate``'s hit times at seed 1), every 0.01 s, each robot-stairs contact whose normal is nearly
horizontal (|n_z| < 0.5: a riser's face, or a step's nose met from the front), counted by robot geometry.

    PYTHONPATH=. python experiments/stairs_sim_to_sim/riser_contacts.py POLICY [--trials 5] [--step-height 0.05]

One JSON line per trial: whether and when it fell; up to the fall, the 0.01 s samples with a riser contact per
geometry (front or rear foot, calf, thigh; trunk) and the mean |force along x| there (N).
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict

import numpy as np
from stairs_trials import stairs_trials

SAMPLE_S = 0.01
HORIZONTAL = 0.5
"""|n_z| below this: the contact pushes mostly sideways or back, as a vertical face does."""


def main(argv: list[str] | None = None) -> int:
    policy_name, policy, protocol, shifts = stairs_trials(__doc__.splitlines()[0], argv)
    from paloco_drake.evaluate import SAMPLE_PERIOD, trial_scenario
    from paloco_drake.evaluation import build_evaluation_diagram, run_scenario

    for shift in shifts:
        scenario = trial_scenario(protocol, float(shift))
        evaluation = build_evaluation_diagram(scenario, policy, log_period=SAMPLE_PERIOD)
        plant = evaluation.scene.plant
        entries: list[tuple[float, str, float]] = []  # (time, geometry kind, |horizontal force along x| in N)

        def probe(run, entries=entries, plant=plant):
            inspector = plant.get_geometry_query_input_port().Eval(run.plant_context).inspector()
            results = plant.get_contact_results_output_port().Eval(run.plant_context)
            touched: dict[str, float] = {}
            for k in range(results.num_point_pair_contacts()):
                info = results.point_pair_contact_info(k)
                pair = info.point_pair()
                names = [inspector.GetName(pair.id_A), inspector.GetName(pair.id_B)]
                stairs = [name for name in names if name.startswith("stair_") or name == "platform"]
                robot = [name.removeprefix("go1::") for name in names if name.startswith("go1::")]
                if not stairs or not robot or abs(float(np.asarray(pair.nhat_BA_W)[2])) >= HORIZONTAL:
                    continue
                leg = "front" if robot[0][:2] in ("FR", "FL") else "rear" if robot[0][:2] in ("RR", "RL") else ""
                part = next((part for part in ("foot", "calf", "thigh") if part in robot[0]), "trunk")
                kind = f"{leg} {part}".strip()
                touched[kind] = touched.get(kind, 0.0) + abs(float(np.asarray(info.contact_force())[0]))
            entries.extend((run.context.get_time(), kind, force) for kind, force in touched.items())

        times = np.arange(1.0, scenario.duration, SAMPLE_S)
        log = run_scenario(evaluation, scenario, events=[(float(t), probe) for t in times])
        fell = bool(log.fallen.any())
        # Up to the fall: what the robot meets on its way, not what it lands on.
        fall_time = float(log.time[np.argmax(log.fallen)]) if fell else np.inf
        samples: dict[str, int] = defaultdict(int)
        forces: dict[str, float] = defaultdict(float)
        for time, kind, force in entries:
            if time < fall_time:
                samples[kind] += 1
                forces[kind] += force
        record = {
            "policy": policy_name,
            "start_shift_s": float(shift),
            "fell": fell,
            "fall_time_s": None if not fell else round(fall_time, 2),
            "riser_contact_samples": dict(sorted(samples.items())),
            "mean_abs_force_x_N": {kind: round(forces[kind] / samples[kind], 1) for kind in sorted(samples)},
        }
        print(json.dumps(record), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
