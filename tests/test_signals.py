"""Excitation signals (DESIGN section 7)."""

import math

import numpy as np
import pytest

from components.runtime.signals import CHANNELS, Excitation, gaussian


@pytest.mark.parametrize("t, expected", [
    (0.0, 0.0), (49.9, 0.0), (50.0, 0.2), (60.0, 0.2 + 0.1 * math.sin(0.05 * 10.0)),
    (200.0, 0.2 + 0.1 * math.sin(0.05 * 150.0)),
])
def test_step_plus_sine(t, expected):
    exc = Excitation({"d_in1_step_amplitude": 0.2, "d_in1_step_time": 50.0,
                      "d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.05,
                      "d_in1_sine_time": 50.0}, t_start=t)
    values = dict(zip(CHANNELS, exc.evaluate()))
    assert values["d_in1"] == pytest.approx(expected, abs=1e-15)
    assert all(v == 0.0 for c, v in values.items() if c != "d_in1")


def test_step_fires_at_the_point_despite_round_off():
    exc = Excitation({"r1_step_amplitude": 1.0, "r1_step_time": 0.3})
    exc.do_step(0.0, 0.1)
    exc.do_step(0.1, 0.1)
    exc.do_step(0.2, 0.1)          # 0.2 + 0.1 = 0.30000000000000004, fine either way
    assert exc.evaluate()[0] == 1.0
    exc = Excitation({"r1_step_amplitude": 1.0, "r1_step_time": 0.3}, t_start=0.3 - 1e-15)
    assert exc.evaluate()[0] == 1.0


def noise_at(times, **params):
    values = []
    for t in times:
        exc = Excitation(params, t_start=t)
        values.append(dict(zip(CHANNELS, exc.evaluate()))["n1"])
    return np.array(values)


def test_noise_is_a_function_of_time_only():
    params = dict(n1_noise_std=0.01, n1_noise_seed=42, n1_noise_period=0.5)

    def stepped(H, steps):
        exc, values = Excitation(params), {}
        for k in range(steps):
            values[round(k * H, 9)] = dict(zip(CHANNELS, exc.evaluate()))["n1"]
            exc.do_step(k * H, H)
        return values

    fine, coarse = stepped(0.1, 500), stepped(0.25, 200)
    common = sorted(set(fine) & set(coarse))
    assert len(common) == 100
    assert [fine[t] for t in common] == [coarse[t] for t in common]
    # held over the period: every point inside one period gives one value
    inside = noise_at([10.0, 10.1, 10.2, 10.3, 10.4], **params)
    assert len(set(inside)) == 1
    assert noise_at([10.5], **params)[0] != inside[0]


def test_noise_statistics():
    samples = np.array([gaussian(7, m) for m in range(40000)])
    assert abs(samples.mean()) < 0.02
    assert samples.std() == pytest.approx(1.0, rel=0.02)
    assert abs(np.corrcoef(samples[:-1], samples[1:])[0, 1]) < 0.02


def test_seeds_give_different_streams():
    a = [gaussian(1, m) for m in range(100)]
    b = [gaussian(2, m) for m in range(100)]
    assert a != b and a == [gaussian(1, m) for m in range(100)]


@pytest.mark.parametrize("params, message", [
    ({"n1_noise_period": 0.0}, "n1_noise_period must be > 0"),
    ({"n2_noise_std": -1.0}, "n2_noise_std must be >= 0"),
    ({"r1_step_amplitude": math.inf}, "r1_step_amplitude must be finite"),
    ({"r9_step_amplitude": 1.0}, "no parameter 'r9_step_amplitude'"),
])
def test_invalid_excitation_parameters(params, message):
    with pytest.raises((ValueError, KeyError), match=message):
        Excitation(params)
