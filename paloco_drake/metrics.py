"""Locomotion figures from recorded trajectories (numpy only), shared by the MuJoCo and Drake evaluations.

Arrays are time-major: (T, N, ...) for T samples of N worlds, with a boolean ``valid`` (T, N) mask
that is False after a world fell (and, if wanted, during a settling period).
"""

from __future__ import annotations

import numpy as np


def masked_mean(values: np.ndarray, valid: np.ndarray) -> float:
    """Mean of values (T, N) or (T, N, K) over the valid (T, N) samples (all K components)."""
    values = np.asarray(values, dtype=float)
    mask = np.asarray(valid, dtype=bool)
    if values.ndim == 3:
        mask = np.repeat(mask[..., None], values.shape[-1], axis=-1)
    return float(values[mask].mean()) if mask.any() else float("nan")


def duty_factors(foot_contact: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Fraction of the valid samples in which each foot is in contact, (4,)."""
    contact = np.asarray(foot_contact, dtype=bool)
    mask = np.asarray(valid, dtype=bool)
    return np.array([contact[..., k][mask].mean() if mask.any() else np.nan for k in range(contact.shape[-1])])


def foot_slip_speed(v_foot_W_xy: np.ndarray, foot_contact: np.ndarray, valid: np.ndarray) -> float:
    """m/s; mean horizontal speed of the feet while they are in contact, over all contacts. (T, N, 4, 2)."""
    speed = np.linalg.norm(np.asarray(v_foot_W_xy, dtype=float), axis=-1)
    in_contact = np.asarray(foot_contact, dtype=bool) & np.asarray(valid, dtype=bool)[..., None]
    return float(speed[in_contact].mean()) if in_contact.any() else float("nan")
