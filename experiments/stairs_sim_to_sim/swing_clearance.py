"""How high each policy lifts its feet: per swing (a foot's run of steps without contact), the peak height of the
foot's lowest point above the ground under it, on flat ground at 1 m/s in MuJoCo (the evaluation env: the model's
joints, the preset's observation noise; figures after 2 s).

    python experiments/stairs_sim_to_sim/swing_clearance.py POLICY [POLICY ...] [--worlds 32] [--duration 8]

POLICY is a shipped name or a policy file. One JSON line per policy: the swings counted, the peak's median and
10th / 90th percentiles (m), the share of swings whose peak is under 5 cm, the swing's mean duration (s), and the
median clearance where the foot has covered a quarter, half and three quarters of its forward travel. A run without
contact shorter than MIN_SWING_S is not a swing (counted as ``shorter_lift_offs``).
"""

from __future__ import annotations

import json
import sys

import numpy as np

MIN_SWING_S = 0.08
"""s: four policy steps; shorter runs without contact are counted apart."""


TRAVEL_FRACTIONS = (0.25, 0.5, 0.75)
"""Points of a swing's forward travel at which its clearance is also taken (where a riser in its path would meet it)."""


def swing_peaks(
    clearance: np.ndarray, contact: np.ndarray, valid: np.ndarray, dt: float, x_foot: np.ndarray
) -> tuple[list, list, list]:
    """Per complete swing (contact -> no contact -> contact, every step valid): its peak clearance, its duration, and
    its clearance where the foot has covered each of TRAVEL_FRACTIONS of its forward travel (NaN for a swing that
    does not move forward). clearance, contact, x_foot: (T, N, 4); valid: (T, N)."""
    peaks, durations, at_travel = [], [], []
    steps, worlds, feet = clearance.shape
    for world in range(worlds):
        for foot in range(feet):
            start = None
            for step in range(1, steps):
                if not valid[step, world]:
                    start = None
                    continue
                if contact[step - 1, world, foot] and not contact[step, world, foot]:
                    start = step - 1  # the last sample in contact: the swing's origin
                elif start is not None and not contact[step - 1, world, foot] and contact[step, world, foot]:
                    height = clearance[start : step + 1, world, foot]
                    travel = x_foot[start : step + 1, world, foot] - x_foot[start, world, foot]
                    peaks.append(float(height.max()))
                    durations.append((step - start - 1) * dt)
                    if travel[-1] > 0.02 and np.all(np.diff(travel) > 0.0):  # np.interp needs it increasing
                        at_travel.append([float(np.interp(f * travel[-1], travel, height)) for f in TRAVEL_FRACTIONS])
                    else:
                        at_travel.append([float("nan")] * len(TRAVEL_FRACTIONS))
                    start = None
    return peaks, durations, at_travel


def measure(policy_name: str, worlds: int, duration: float, settle: float = 2.0) -> dict:
    from paloco_drake.policies import load_policy
    from training.env.config import load_env_config
    from training.env.go1_env import Go1MujocoEnv
    from training.evaluation.protocols import env_config_for_policy, evaluation_env_config, policy_runner

    policy = load_policy(policy_name)
    config = evaluation_env_config(
        load_env_config("cpu"), num_envs=worlds, duration=duration, command=(1, 0, 0), seed=3
    )
    groups, act = policy_runner(policy, None)
    env = Go1MujocoEnv(env_config_for_policy(config, policy), observation_groups=groups)
    threshold = config.rewards.contact_force_threshold
    obs = env.get_observations()
    alive = np.ones(env.num_envs, dtype=bool)
    clearance, contact, valid, x_foot = [], [], [], []
    settle_steps = int(round(settle / env.dt))
    for step in range(env.max_episode_length - 1):  # the last step resets every world
        obs, _, dones, extras = env.step(act(obs))
        alive &= ~(dones.numpy() & ~extras["time_outs"].numpy())
        q = env.robot_quantities()
        clearance.append(np.asarray(env.foot_clearance_above_ground(q)))
        contact.append(np.linalg.norm(np.asarray(q.foot_force_W), axis=-1) > threshold)
        valid.append(alive & (step >= settle_steps))
        x_foot.append(np.asarray(q.p_WF)[..., 0])
    dt = env.dt
    env.close()
    peaks, durations, at_travel = swing_peaks(
        np.stack(clearance), np.stack(contact), np.stack(valid), dt, np.stack(x_foot)
    )
    return {"policy": policy_name, **swing_summary(peaks, durations, at_travel), "survival_rate": float(alive.mean())}


def swing_summary(peaks: list, durations: list, at_travel: list) -> dict:
    """The figures of swing_peaks' swings (the module docstring's), those shorter than MIN_SWING_S counted apart."""
    peaks, durations, at_travel = np.asarray(peaks), np.asarray(durations), np.asarray(at_travel)
    # A lift-off of one to three steps is a foot bouncing or skimming at touch-down, not a step.
    real = durations >= MIN_SWING_S
    flickers = int((~real).sum())
    at_travel = at_travel[real]
    peaks, durations = peaks[real], durations[real]
    if peaks.size == 0:
        return {"swings": 0, "shorter_lift_offs": flickers}
    return {
        "swings": int(peaks.size),
        "shorter_lift_offs": flickers,
        "peak_median_m": float(np.median(peaks)),
        "peak_p10_m": float(np.percentile(peaks, 10)),
        "peak_p90_m": float(np.percentile(peaks, 90)),
        "share_under_5cm": float((peaks < 0.05).mean()),
        "mean_swing_s": float(np.mean(durations)),
        # Median clearance where the foot has covered a quarter, half and three quarters of its forward travel.
        "at_travel_median_m": {str(f): float(np.nanmedian(at_travel[:, k])) for k, f in enumerate(TRAVEL_FRACTIONS)},
        "swings_moving_forward": int(np.isfinite(at_travel[:, 0]).sum()),
    }


def main(argv: list[str] | None = None) -> int:
    from paloco_drake.cli import OneLineErrorParser

    parser = OneLineErrorParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--worlds", type=int, default=32)
    parser.add_argument("--duration", type=float, default=8.0, help="s; figures after 2 s")
    arguments = parser.parse_args(argv)
    if not 1 <= arguments.worlds <= 4096:
        parser.error(f"--worlds must be in [1, 4096], got {arguments.worlds}")
    if not 3.0 <= arguments.duration <= 120.0:
        parser.error(f"--duration must be in [3, 120] s (figures start at 2 s), got {arguments.duration}")
    from stairs_trials import load_policies

    load_policies(parser, arguments.policies)
    for name in arguments.policies:
        print(json.dumps(measure(name, arguments.worlds, arguments.duration)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
