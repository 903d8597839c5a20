"""Uncertainty of the paper figures (scipy.stats): Wilson intervals of rates, bootstrap intervals of means."""

from __future__ import annotations

import math

import numpy as np

from paloco_drake.metrics import wilson_interval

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
    from scipy.stats import bootstrap

    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return {"mean": math.nan, "low": math.nan, "high": math.nan, "n": 0}
    mean = float(values.mean())
    if values.size == 1:  # scipy's bootstrap needs two values; every resample of one is that value
        return {"mean": mean, "low": mean, "high": mean, "n": 1}
    # One batch of resamples from a generator seeded here: the draws (and so the interval) are those of numpy's
    # integers(0, n, (samples, n)), the same for the same inputs.
    result = bootstrap(
        (values,),
        np.mean,
        confidence_level=level,
        n_resamples=samples,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    interval = result.confidence_interval
    return {"mean": mean, "low": float(interval.low), "high": float(interval.high), "n": int(values.size)}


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
