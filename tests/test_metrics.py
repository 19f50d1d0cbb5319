"""Metrics against closed-form answers."""

import math

import numpy as np
import pytest

from components import metrics


def test_integrals_of_known_signals():
    t = np.linspace(0.0, 2.0, 2001)
    assert metrics.iae(t, -np.ones_like(t)) == pytest.approx(2.0, rel=1e-12)
    assert metrics.ise(t, t) == pytest.approx(8.0 / 3.0, rel=1e-6)
    assert metrics.iae(t, np.sin(np.pi * t)) == pytest.approx(4.0 / np.pi, rel=1e-6)


def test_settling_time_of_an_exponential_decay():
    t = np.linspace(0.0, 200.0, 200001)
    tau, t0 = 10.0, 20.0
    e = np.where(t >= t0, np.exp(-(t - t0) / tau), 0.0)
    assert metrics.settling_time(t, e, t0) == pytest.approx(tau * math.log(20.0), abs=2e-3)


def test_persistent_oscillation_has_not_settled():
    t = np.linspace(0.0, 1000.0, 10001)
    assert metrics.settling_time(t, np.sin(0.01 * t)) is None


@pytest.mark.parametrize("u, expected", [([0, 1, 0, 2], 4.0), ([3, 3, 3], 0.0), ([1, -1], 2.0)])
def test_total_variation(u, expected):
    assert metrics.total_variation(u) == expected


def test_rms_after_a_transient():
    t = np.linspace(0.0, 100.0, 100001)
    x = np.where(t < 50.0, 100.0, np.sin(2 * np.pi * t))
    assert metrics.rms_after(t, x, 50.0) == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    with pytest.raises(ValueError, match="no samples after"):
        metrics.rms_after(t, x, 500.0)
