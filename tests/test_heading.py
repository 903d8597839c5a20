"""The heading hold's rule (paloco_drake.heading): one definition for Drake's HeadingHold and the MuJoCo env."""

import math

import numpy as np
import pytest
import torch

from paloco_drake.heading import heading_hold_yaw_rate, wrap_angle


def test_the_wrap_is_the_ieee_remainder_to_the_bit():
    angles = np.random.default_rng(0).uniform(-4 * math.pi + 1e-9, 4 * math.pi - 1e-9, 10_000)
    expected = np.array([math.remainder(angle, 2 * math.pi) for angle in angles])
    np.testing.assert_array_equal(wrap_angle(angles), expected)


@pytest.mark.parametrize(
    ("target", "yaw", "expected"),
    [(0.0, 0.3, -0.15), (0.0, -3.0, 1.0), (0.0, 3.0, -1.0), (3.0, -3.0, 0.5 * (6.0 - 2 * math.pi))],
)
def test_the_yaw_rate_steers_back_the_short_way_within_its_bound(target, yaw, expected):
    assert heading_hold_yaw_rate(target, yaw) == pytest.approx(expected, abs=1e-12)
    assert isinstance(heading_hold_yaw_rate(target, yaw), float)


def test_arrays_and_tensors_get_the_scalar_rule_elementwise():
    rng = np.random.default_rng(1)
    targets, yaws = rng.uniform(-math.pi, math.pi, 64), rng.uniform(-math.pi, math.pi, 64)
    scalar = np.array([heading_hold_yaw_rate(float(t), float(y)) for t, y in zip(targets, yaws)])
    np.testing.assert_array_equal(heading_hold_yaw_rate(targets, yaws), scalar)
    tensor = heading_hold_yaw_rate(torch.from_numpy(targets), torch.from_numpy(yaws))
    assert isinstance(tensor, torch.Tensor)
    np.testing.assert_allclose(tensor.numpy(), scalar, atol=1e-12)
