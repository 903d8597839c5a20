"""Locomotion figures from recorded trajectories (numpy, and scipy.stats for intervals), shared by the MuJoCo and
Drake evaluations.

Arrays are time-major: (T, N, ...) for T samples of N worlds, with a boolean ``valid`` (T, N) mask
that is False after a world fell (and, if wanted, during a settling period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def masked_mean(values: np.ndarray, valid: np.ndarray) -> float:
    """Mean of values (T, N) or (T, N, K) over the valid (T, N) samples (all K components)."""
    values = np.asarray(values, dtype=float)
    mask = np.asarray(valid, dtype=bool)
    if values.ndim == 3:
        mask = np.repeat(mask[..., None], values.shape[-1], axis=-1)
    return float(values[mask].mean()) if mask.any() else float("nan")


def mean_abs_per_world_mean(values: np.ndarray, valid: np.ndarray) -> float:
    """Mean over the worlds (with a valid sample) of |the world's mean of values (T, N) over its valid samples|.

    Of the yaw rate: how far each robot turns on average, which a mean over all worlds hides when some turn left
    and others right."""
    values = np.asarray(values, dtype=float)
    mask = np.asarray(valid, dtype=bool)
    counts = mask.sum(axis=0)
    seen = counts > 0
    if not seen.any():
        return float("nan")
    sums = np.where(mask, values, 0.0).sum(axis=0)
    return float(np.abs(sums[seen] / counts[seen]).mean())


def duty_factors(foot_contact: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Fraction of the valid samples in which each foot is in contact, (4,)."""
    contact = np.asarray(foot_contact, dtype=bool)
    mask = np.asarray(valid, dtype=bool)
    return np.array([contact[..., k][mask].mean() if mask.any() else np.nan for k in range(contact.shape[-1])])


def foot_bottom_velocity(v_WF: np.ndarray, w_WF: np.ndarray, foot_radius: float) -> np.ndarray:
    """m/s; velocity of the foot sphere's lowest material point, from its centre's velocity and angular velocity.

    This is the velocity of the foot at the contact on flat ground (approximately on terrain): zero for a
    foot that rolls without slipping, whose centre still moves at radius x angular velocity (about
    0.07 m/s for a Go1 stance leg swinging back at 3 rad/s). Shapes (..., 3), world frame.
    """
    r_FC_W = np.array([0.0, 0.0, -foot_radius])
    return np.asarray(v_WF, dtype=float) + np.cross(np.asarray(w_WF, dtype=float), r_FC_W)


def foot_slip_speed(v_foot_W_xy: np.ndarray, foot_contact: np.ndarray, valid: np.ndarray) -> float:
    """m/s; mean horizontal speed of the feet while they are in contact, over all contacts. (T, N, 4, 2)."""
    speed = np.linalg.norm(np.asarray(v_foot_W_xy, dtype=float), axis=-1)
    in_contact = np.asarray(foot_contact, dtype=bool) & np.asarray(valid, dtype=bool)[..., None]
    return float(speed[in_contact].mean()) if in_contact.any() else float("nan")


# The impact protocol -------------------------------------------------------------------------------


@dataclass(frozen=True)
class RecoveryTolerances:
    """When a robot counts as recovered from a hit (the RT figure).

    Recovered at the first time, after the pulse ended, from which the smoothed lateral velocity stays within
    ``lateral_velocity`` of its pre-hit mean and the smoothed trunk height within ``height`` of its pre-hit mean,
    both for ``hold`` seconds. Smoothing (a centred moving average) removes the trot's own sway, about
    +-0.1 m/s and +-0.01 m at a stride's frequency, so that it is not mistaken for the hit's effect; ``hold``
    keeps a velocity that only swings through the band from counting.
    """

    lateral_velocity: float = 0.25
    """m/s; band around the pre-hit mean lateral velocity."""
    height: float = 0.03
    """m; band around the pre-hit mean trunk height."""
    hold: float = 0.5
    """s; how long both must stay in their bands."""
    smoothing: float = 0.2
    """s; width of the centred moving average (0: none)."""
    reference_window: float = 1.0
    """s before the hit over which the pre-hit means are taken."""


def centred_moving_average(values: np.ndarray, window_samples: int) -> np.ndarray:
    """Moving average along axis 0 of (T, ...) over window_samples (odd-rounded), edges padded with edge values."""
    values = np.asarray(values, dtype=float)
    half = int(window_samples) // 2
    if half < 1:
        return values.copy()
    padded = np.concatenate([np.repeat(values[:1], half, axis=0), values, np.repeat(values[-1:], half, axis=0)])
    cumulative = np.concatenate([np.zeros_like(values[:1]), np.cumsum(padded, axis=0)])
    width = 2 * half + 1
    return (cumulative[width:] - cumulative[:-width]) / width


LATERAL_OFFSET_PARTS = ("lateral_slide", "heading_change")
"""The parts of LO that impact_trial_metrics measures beside it (heading_change given a heading)."""


def impact_trial_metrics(
    lateral_position: np.ndarray,
    lateral_velocity: np.ndarray,
    height: np.ndarray,
    fallen: np.ndarray,
    hit_index: np.ndarray,
    dt: float,
    pulse_duration: float = 0.1,
    outcome_window: float = 5.0,
    height_window: float = 2.0,
    tolerances: RecoveryTolerances = RecoveryTolerances(),
    heading: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Per-trial success, LO, RT and HO of lateral hits, from (T, N) samples at times k dt.

    lateral_position: m; the trunk's position along the push direction (horizontal, fixed in the world at the
    hit), so LO includes walking off the line after a heading change. lateral_velocity: m/s; the trunk's
    velocity along its own y axis (v_WB_B[1]), the one RT watches: a robot that walks straight again at its
    new heading has recovered. height: m; trunk height above the ground. fallen: True from the first sample
    after a fall on.
    hit_index: (N,) sample at which each pulse starts (the sample is the state just before the hit).
    Returns (N,) arrays: ``success`` (no fall within outcome_window after the hit, and the record covers it),
    ``lateral_offset`` (m, largest |lateral position - its value just before the hit| after the hit, up to a
    fall), ``recovery_time`` (s from the hit, see RecoveryTolerances; NaN if not recovered in the window),
    ``height_offset`` (m, mean height change over height_window after the hit vs the pre-hit mean; NaN after a
    fall within it), and two parts of LO: ``lateral_slide`` (m, largest |time integral of lateral_velocity from the
    hit| up to the window's end or a fall: the sideways drift in the trunk's own frame, which a turn does not make)
    and, given `heading`, ``heading_change`` (rad, the heading's change from the hit to the window's last upright
    sample, wrapped to [-pi, pi]). heading: rad, (T, N); the trunk's yaw, negated for a push toward the trunk's right,
    so that + is a turn toward the push. After a hit, LO is mostly the slide plus the walk at the turned heading:
    about the distance walked in the window times the heading change (experiments/heading_commands/).
    """
    lateral_position = np.asarray(lateral_position, dtype=float)
    lateral_velocity = np.asarray(lateral_velocity, dtype=float)
    height = np.asarray(height, dtype=float)
    fallen = np.asarray(fallen, dtype=bool)
    T, N = lateral_position.shape
    smoothing_samples = int(round(tolerances.smoothing / dt))
    smooth_velocity = centred_moving_average(lateral_velocity, smoothing_samples)
    smooth_height = centred_moving_average(height, smoothing_samples)
    outcome_samples = int(round(outcome_window / dt))
    height_samples = int(round(height_window / dt))
    reference_samples = max(int(round(tolerances.reference_window / dt)), 1)
    pulse_samples = int(round(pulse_duration / dt))
    hold_samples = max(int(round(tolerances.hold / dt)), 1)
    names = ("lateral_offset", "recovery_time", "height_offset", *LATERAL_OFFSET_PARTS)
    results = {name: np.full(N, np.nan) for name in names if heading is not None or name != "heading_change"}
    results["success"] = np.zeros(N, dtype=bool)
    for trial in range(N):
        hit = int(hit_index[trial])
        end = min(hit + outcome_samples, T)
        alive = ~fallen[hit:end, trial]
        upright = int(np.argmin(alive)) if not alive.all() else end - hit  # samples before a fall
        results["success"][trial] = bool(alive.all()) and hit + outcome_samples <= T
        if upright == 0:
            continue
        offset = lateral_position[hit : hit + upright, trial] - lateral_position[hit, trial]
        results["lateral_offset"][trial] = float(np.abs(offset).max())
        slide = np.cumsum(lateral_velocity[hit : hit + upright, trial]) * dt
        results["lateral_slide"][trial] = float(np.abs(slide).max())
        if heading is not None:
            turned = float(heading[hit + upright - 1, trial] - heading[hit, trial])
            results["heading_change"][trial] = math.remainder(turned, 2.0 * math.pi)
        before = slice(max(hit - reference_samples, 0), max(hit, 1))
        reference_velocity = lateral_velocity[before, trial].mean()
        reference_height = height[before, trial].mean()
        if upright >= height_samples:
            results["height_offset"][trial] = float(
                (height[hit : hit + height_samples, trial] - reference_height).mean()
            )
        within = (
            np.abs(smooth_velocity[hit : hit + upright, trial] - reference_velocity) <= tolerances.lateral_velocity
        ) & (np.abs(smooth_height[hit : hit + upright, trial] - reference_height) <= tolerances.height)
        for start in range(pulse_samples, upright - hold_samples + 1):
            if within[start : start + hold_samples].all():
                results["recovery_time"][trial] = start * dt
                break
    return results


def impact_summary(trials: dict[str, np.ndarray]) -> dict[str, float]:
    """success_rate over all trials; LO, RT (recovered ones), HO as means over the successful trials."""
    success = np.asarray(trials["success"], dtype=bool)

    def mean_over_successes(values: np.ndarray) -> float:
        values = np.asarray(values, dtype=float)[success]
        values = values[np.isfinite(values)]
        return float(values.mean()) if values.size else float("nan")

    recovered = success & np.isfinite(np.asarray(trials["recovery_time"], dtype=float))
    return {
        "success_rate": float(success.mean()) if success.size else float("nan"),
        "lateral_offset": mean_over_successes(trials["lateral_offset"]),
        "recovery_time": mean_over_successes(trials["recovery_time"]),
        "recovered_rate": float(recovered.mean()) if success.size else float("nan"),
        "height_offset": mean_over_successes(trials["height_offset"]),
        **{name: mean_over_successes(trials[name]) for name in LATERAL_OFFSET_PARTS if name in trials},
    }


def wilson_interval(successes: int, trials: int, confidence_level: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval (95 % by default) of a success rate, scipy.stats.binomtest's proportion_ci; NaNs
    for no trials."""
    if trials == 0:
        return (float("nan"), float("nan"))
    from scipy.stats import binomtest

    interval = binomtest(int(successes), int(trials)).proportion_ci(confidence_level=confidence_level, method="wilson")
    return (float(interval.low), float(interval.high))
