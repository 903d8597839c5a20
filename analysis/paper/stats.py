"""Uncertainty of the paper figures: Wilson intervals of rates, bootstrap intervals of means (numpy only)."""

from __future__ import annotations

import math

import numpy as np

from paloco_drake.evaluate import wilson_interval

BOOTSTRAP_SAMPLES = 2000
"""Resamples of a bootstrap interval."""
BOOTSTRAP_SEED = 0
"""Seed of the bootstrap's generator: the same inputs give the same interval."""


def rate_with_interval(successes: np.ndarray) -> dict[str, float]:
    """A success rate (0..1) of boolean trials, with its Wilson 95 % interval and the number of trials."""
    successes = np.asarray(successes, dtype=bool)
    low, high = wilson_interval(int(successes.sum()), int(successes.size))
    rate = float(successes.mean()) if successes.size else math.nan
    return {"rate": rate, "low": low, "high": high, "n": int(successes.size)}


def bootstrap_mean_interval(
    values: np.ndarray, level: float = 0.95, samples: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED
) -> dict[str, float]:
    """The mean of the finite values with a percentile bootstrap interval at `level`, and how many there were.

    No finite value: NaN mean and interval (n = 0); one value: the interval is that value.
    """
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return {"mean": math.nan, "low": math.nan, "high": math.nan, "n": 0}
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, values.size, size=(samples, values.size))].mean(axis=1)
    tail = 50.0 * (1.0 - level)
    low, high = np.percentile(means, [tail, 100.0 - tail])
    return {"mean": float(values.mean()), "low": float(low), "high": float(high), "n": int(values.size)}


def format_rate(interval: dict[str, float]) -> str:
    """'90 % [79, 96] (n=50)'."""
    if interval["n"] == 0:
        return "-"
    return (
        f"{100 * interval['rate']:.0f} % [{100 * interval['low']:.0f}, {100 * interval['high']:.0f}] "
        f"(n={interval['n']})"
    )


def format_mean(interval: dict[str, float], digits: int = 2) -> str:
    """'0.55 [0.50, 0.61]'; '-' with no value."""
    if interval["n"] == 0:
        return "-"
    return f"{interval['mean']:.{digits}f} [{interval['low']:.{digits}f}, {interval['high']:.{digits}f}]"


__all__ = ["bootstrap_mean_interval", "format_mean", "format_rate", "rate_with_interval", "wilson_interval"]
