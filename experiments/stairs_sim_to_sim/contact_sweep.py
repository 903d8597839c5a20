"""Drake's stairs with the heading held under other contact parameters: per setting STIFFNESS,RELAXATION (N/m, s:
paloco_drake.scene.ContactParameters' point_contact_stiffness and relaxation_time, on every robot and terrain
geometry; the suite's are 2e5,0.02), the suite's first trials (stairs_trials.py), and how many reached the top and
stayed upright. --joint-pd plant runs the joint PD inside the plant (PlantConfig.joint_pd; the suite's is system).

    PYTHONPATH=. python experiments/stairs_sim_to_sim/contact_sweep.py POLICY --setting 2e5,0.02 [--setting ...]
        [--trials 10] [--step-height 0.05] [--joint-pd system|plant]

One JSON line per setting.
"""

from __future__ import annotations

import json
import sys

from stairs_trials import stairs_trials


def parse_setting(text: str) -> tuple[float, float]:
    stiffness, relaxation = (float(value) for value in text.split(","))
    if not (0.0 < stiffness < 1e9 and 0.0 <= relaxation < 1.0):
        raise ValueError(text)
    return stiffness, relaxation


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    settings_text = [argv[k + 1] for k, value in enumerate(argv[:-1]) if value == "--setting"]
    rest = [value for k, value in enumerate(argv) if value != "--setting" and (k == 0 or argv[k - 1] != "--setting")]
    joint_pd = "system"
    if "--joint-pd" in rest:
        k = rest.index("--joint-pd")
        joint_pd = rest[k + 1] if k + 1 < len(rest) else ""
        del rest[k : k + 2]
        if joint_pd not in ("system", "plant"):
            print(f"error: --joint-pd must be system or plant, got {joint_pd!r}")
            return 2
    try:
        settings = [parse_setting(text) for text in settings_text]
    except ValueError as error:
        print(f"error: --setting must be STIFFNESS,RELAXATION (N/m in (0, 1e9), s in [0, 1)), got {error}")
        return 2
    if not settings:
        print("error: give at least one --setting STIFFNESS,RELAXATION")
        return 2
    policy_name, policy, protocol, shifts = stairs_trials(__doc__.splitlines()[0], rest)
    from paloco_drake.evaluate import SAMPLE_PERIOD, reached_stairs_top, trial_scenario
    from paloco_drake.evaluation import build_evaluation_diagram, run_scenario
    from paloco_drake.scene import ContactParameters, PlantConfig

    for stiffness, relaxation in settings:
        plant_config = PlantConfig(
            contact=ContactParameters(point_contact_stiffness=stiffness, relaxation_time=relaxation), joint_pd=joint_pd
        )
        top = upright = 0
        for shift in shifts:
            scenario = trial_scenario(protocol, float(shift))
            log = run_scenario(
                build_evaluation_diagram(scenario, policy, plant_config, log_period=SAMPLE_PERIOD), scenario
            )
            fell = bool(log.fallen.any())
            upright += not fell
            top += reached_stairs_top(fell, log.p_WB[-1])
        record = {
            "policy": policy_name,
            "point_contact_stiffness": stiffness,
            "relaxation_time": relaxation,
            "joint_pd": joint_pd,
            "trials": len(shifts),
            "reached_top": int(top),
            "upright": int(upright),
        }
        print(json.dumps(record), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
