"""analysis.paper's intervals on inputs with known answers, and its small decision rules."""

import math

import numpy as np
import pytest

from analysis.paper.stats import bootstrap_mean_interval, format_rate, rate_with_interval, wilson_interval


@pytest.mark.parametrize("successes, trials", [(8, 10), (45, 50), (1, 50), (25, 50)])
def test_wilson_bounds_solve_the_score_equation(successes, trials):
    # The Wilson interval's ends are the p with (p_hat - p)^2 = z^2 p (1 - p) / n.
    z, p_hat = 1.96, successes / trials
    low, high = wilson_interval(successes, trials)
    for p in (low, high):
        assert (p_hat - p) ** 2 == pytest.approx(z * z * p * (1 - p) / trials, rel=1e-9)
    assert low < p_hat < high


def test_wilson_at_the_edges():
    low, high = wilson_interval(0, 10)
    assert low == 0.0
    assert high == pytest.approx(1.96**2 / (10 + 1.96**2))  # 0.2775
    low, high = wilson_interval(10, 10)
    assert high == 1.0 and low == pytest.approx(10 / (10 + 1.96**2))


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
