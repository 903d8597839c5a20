"""How high each policy lifts its feet in Drake, on flat ground at 1 m/s: swing_clearance.py's figures from Drake
walks (the evaluation's walk trials, the model's joints, no observation noise; figures after 2 s of walking).

    PYTHONPATH=. python experiments/stairs_sim_to_sim/drake_swing_clearance.py POLICY [POLICY ...] [--trials 4]

POLICY is a shipped name or a policy file. One JSON line per policy, with swing_clearance.py's fields. A foot's
lowest point is its sphere's centre less the radius; the ground is at z = 0; a foot is in contact where the
evaluation's FootContactSensor flags it (|F| > 1 N, the training env's threshold).
"""

from __future__ import annotations

import json
import sys

import numpy as np
from swing_clearance import swing_peaks, swing_summary

WALK_SETTLE_S = 2.0
"""s of walking before the swings are counted (as swing_clearance.py's 2 s after spawn)."""


def foot_positions(evaluation, states: np.ndarray) -> np.ndarray:
    """m; (T, 4, 3) world positions of the foot spheres' centres, leg order, from the plant states (T, nx)."""
    from paloco_drake.models.go1 import constants

    plant = evaluation.scene.plant
    context = plant.CreateDefaultContext()
    instance = evaluation.scene.model_instance
    calves = [plant.GetBodyByName(f"{leg}_calf", instance) for leg in constants.LEG_NAMES]
    positions = np.zeros((len(states), 4, 3))
    for k, x in enumerate(states):
        plant.SetPositionsAndVelocities(context, instance, x)
        for leg, calf in enumerate(calves):
            positions[k, leg] = plant.EvalBodyPoseInWorld(context, calf).multiply(constants.p_CalfFoot_Calf)
    return positions


def measure(policy_name: str, trials: int) -> dict:
    from paloco_drake.evaluate import STAND_S, Protocol, hit_times, trial_scenario
    from paloco_drake.evaluation import ScenarioRun, build_evaluation_diagram
    from paloco_drake.models.go1 import constants
    from paloco_drake.policies import load_policy

    policy = load_policy(policy_name)
    protocol = Protocol("walk")
    peaks, durations, at_travel, fell = [], [], [], 0
    for shift in hit_times(protocol, trials, seed=1):
        scenario = trial_scenario(protocol, float(shift))
        evaluation = build_evaluation_diagram(scenario, policy)
        run = ScenarioRun(evaluation, scenario)
        run.advance_to(scenario.duration)
        log = run.log()
        feet = foot_positions(evaluation, evaluation.loggers["state"].FindLog(run.context).data().T)
        clearance = feet[..., 2] - constants.FOOT_RADIUS
        contact = log.foot_contact > 0.5
        valid = (log.time >= STAND_S + float(shift) + WALK_SETTLE_S) & ~log.fallen
        fell += bool(log.fallen.any())
        dt = float(np.median(np.diff(log.time)))
        p, d, a = swing_peaks(clearance[:, None], contact[:, None], valid[:, None], dt, feet[:, None, :, 0])
        peaks += p
        durations += d
        at_travel += a
    return {
        "policy": policy_name,
        "simulator": "drake",
        **swing_summary(peaks, durations, at_travel),
        "trials_fallen": fell,
    }


def main(argv: list[str] | None = None) -> int:
    from paloco_drake.cli import OneLineErrorParser

    parser = OneLineErrorParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--trials", type=int, default=4)
    arguments = parser.parse_args(argv)
    if not 1 <= arguments.trials <= 100:
        parser.error(f"--trials must be in [1, 100], got {arguments.trials}")
    from stairs_trials import load_policies

    load_policies(parser, arguments.policies)
    for name in arguments.policies:
        print(json.dumps(measure(name, arguments.trials)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
