"""analysis.paper's intervals on inputs with known answers, and its small decision rules."""

import math

import numpy as np
import pytest

from analysis.paper.stats import bootstrap_mean_interval, format_mean, format_rate, rate_with_interval, wilson_interval

Z_95 = 1.959963984540054
"""The standard normal's 97.5 % quantile (scipy.stats.norm.ppf(0.975)), the z of a 95 % interval."""


@pytest.mark.parametrize("successes, trials", [(8, 10), (45, 50), (1, 50), (25, 50)])
def test_wilson_bounds_solve_the_score_equation(successes, trials):
    # The Wilson interval's ends are the p with (p_hat - p)^2 = z^2 p (1 - p) / n.
    z, p_hat = Z_95, successes / trials
    low, high = wilson_interval(successes, trials)
    for p in (low, high):
        assert (p_hat - p) ** 2 == pytest.approx(z * z * p * (1 - p) / trials, rel=1e-9)
    assert low < p_hat < high


def test_wilson_at_the_edges():
    low, high = wilson_interval(0, 10)
    assert low == 0.0
    assert high == pytest.approx(Z_95**2 / (10 + Z_95**2))  # 0.2775
    low, high = wilson_interval(10, 10)
    assert high == 1.0 and low == pytest.approx(10 / (10 + Z_95**2))
    assert all(math.isnan(end) for end in wilson_interval(0, 0))


def closed_form_wilson(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """The hand-written interval the project printed before it used scipy (z rounded to 1.96)."""
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return (max(0.0, centre - half), min(1.0, centre + half))


ROUNDING_TIES = {
    # (successes, trials, end): (printed before, printed now). The ends lie within 1e-5 of a half percent, where
    # z = 1.96 and the exact 1.95996... round to either side; no trial count the project uses (10, 20, 50) is one.
    (1, 9, "high"): ("44", "43"),
    (8, 9, "low"): ("56", "57"),
    (4, 51, "high"): ("19", "18"),
    (47, 51, "low"): ("81", "82"),
    (54, 256, "high"): ("27", "26"),
    (202, 256, "low"): ("73", "74"),
    (58, 278, "low"): ("16", "17"),
    (220, 278, "high"): ("84", "83"),
}


@pytest.mark.slow  # 45 000 binomial tests, about 20 s
def test_wilson_prints_as_the_closed_form_did_over_every_count_to_300():
    changed = {}
    for trials in range(1, 301):
        for successes in range(trials + 1):
            before, now = closed_form_wilson(successes, trials), wilson_interval(successes, trials)
            assert now == pytest.approx(before, abs=2e-5), (successes, trials)
            for end, old, new in zip(("low", "high"), before, now):
                if f"{100 * old:.0f}" != f"{100 * new:.0f}":
                    changed[(successes, trials, end)] = (f"{100 * old:.0f}", f"{100 * new:.0f}")
    assert changed == ROUNDING_TIES


def test_rate_with_interval_counts_trials():
    interval = rate_with_interval(np.array([True] * 45 + [False] * 5))
    assert interval["rate"] == 0.9 and interval["n"] == 50
    assert (interval["low"], interval["high"]) == pytest.approx(wilson_interval(45, 50))
    assert format_rate(interval) == "90 % [79, 96] (n=50)"


def test_bootstrap_of_a_constant_is_the_constant():
    interval = bootstrap_mean_interval(np.full(20, 0.45))
    assert (interval["mean"], interval["low"], interval["high"], interval["n"]) == pytest.approx((0.45, 0.45, 0.45, 20))


def test_bootstrap_interval_has_the_normal_width():
    # 50 zeros and 50 ones: mean 0.5, standard error 0.05, so a 95 % interval of about 0.5 +- 0.098.
    interval = bootstrap_mean_interval(np.array([0.0, 1.0] * 50))
    assert interval["mean"] == 0.5
    assert interval["low"] == pytest.approx(0.5 - 1.96 * 0.05, abs=0.015)
    assert interval["high"] == pytest.approx(0.5 + 1.96 * 0.05, abs=0.015)


def resampled_by_hand(values: np.ndarray, level: float = 0.95, samples: int = 2000, seed: int = 0):
    """The percentile bootstrap the project computed before it used scipy (numpy's draws and percentiles)."""
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, values.size, size=(samples, values.size))].mean(axis=1)
    tail = 50.0 * (1.0 - level)
    return tuple(np.percentile(means, [tail, 100.0 - tail]))


def test_bootstrap_is_the_resampling_by_hand_to_rounding():
    rng = np.random.default_rng(7)
    for size in (2, 3, 5, 10, 20, 50):
        for scale in (0.01, 0.3, 2.0):
            values = rng.normal(1.0, scale, size)
            interval = bootstrap_mean_interval(values)
            low, high = resampled_by_hand(values)
            assert (interval["low"], interval["high"]) == pytest.approx((low, high), abs=1e-12, rel=1e-12)
            assert format_mean(interval, 3) == format_mean({**interval, "low": low, "high": high}, 3)
    values = rng.uniform(0.0, 2.0, 30)
    interval = bootstrap_mean_interval(values, level=0.9, samples=500, seed=3)
    assert (interval["low"], interval["high"]) == pytest.approx(resampled_by_hand(values, 0.9, 500, 3), abs=1e-12)


def test_bootstrap_of_one_value_is_that_value():
    assert bootstrap_mean_interval(np.array([0.7])) == {"mean": 0.7, "low": 0.7, "high": 0.7, "n": 1}


def test_bootstrap_ignores_undefined_values_and_is_seeded():
    values = np.array([1.0, 2.0, math.nan, 3.0, 4.0])
    first, second = bootstrap_mean_interval(values), bootstrap_mean_interval(values)
    assert first == second
    assert first["n"] == 4 and first["mean"] == 2.5
    assert 1.0 <= first["low"] < 2.5 < first["high"] <= 4.0
    empty = bootstrap_mean_interval(np.array([math.nan]))
    assert empty["n"] == 0 and math.isnan(empty["mean"])


def test_sweep_threshold_is_the_first_impulse_below_90_percent():
    from analysis.paper.sweep import first_failure

    rows = [
        {"policy": "robust", "impulse": 30.0, "success_rate": 0.5},
        {"policy": "robust", "impulse": 10.0, "success_rate": 1.0},
        {"policy": "robust", "impulse": 20.0, "success_rate": 0.8},
        {"policy": "paloco", "impulse": 10.0, "success_rate": 0.9},
    ]
    assert first_failure(rows, "robust") == 20.0
    assert first_failure(rows, "paloco") is None


def test_residual_judged_only_where_intervals_are_apart():
    from analysis.paper.residual import judge

    row = {"figure": "recovery_time", "mefa": 1.0, "mefa_low": 0.9, "mefa_high": 1.1, "mefa_n": 50, "paloco_n": 50}
    assert judge({**row, "paloco": 0.5, "paloco_low": 0.4, "paloco_high": 0.6}) == "helps"
    assert judge({**row, "paloco": 0.95, "paloco_low": 0.85, "paloco_high": 1.05}) == "no difference"
    assert judge({**row, "paloco": 1.5, "paloco_low": 1.4, "paloco_high": 1.6}) == "hurts"
    success = {"figure": "success_rate", "mefa": 0.5, "mefa_low": 0.3, "mefa_high": 0.7, "mefa_n": 50, "paloco_n": 50}
    assert judge({**success, "paloco": 0.95, "paloco_low": 0.8, "paloco_high": 1.0}) == "helps"
    # One trial each: a degenerate bootstrap interval, not judged.
    assert judge({**row, "mefa_n": 1, "paloco": 0.5, "paloco_low": 0.5, "paloco_high": 0.5}) == "n/a"
