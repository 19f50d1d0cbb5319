"""The delayed LTI primitive against analytic answers and scipy (DESIGN section 3)."""

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from hypothesis import given, settings, strategies as st

from components.runtime.lti import DelayedLTI, expm, realise
from components.runtime.plant import NOMINAL, REAL, ElementParameters, element_transfer_function
from conftest import sopdt_step


@pytest.mark.parametrize("scale", [1e-4, 1e-2, 0.3, 1.0, 7.0, 60.0, 900.0])
@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_expm_matches_scipy(n, scale):
    rng = np.random.default_rng(n * 1000 + int(scale * 10))
    a = rng.normal(size=(n, n)) * scale / n
    expected = scipy.linalg.expm(a)
    # normwise relative error: both are backward stable, so they agree to a
    # modest multiple of the conditioning times the unit round-off
    error = np.linalg.norm(expm(a) - expected, 1) / np.linalg.norm(expected, 1)
    assert error < 1e-12 * max(1.0, np.linalg.norm(a, 1))


def test_expm_singular_augmented_matrix():
    # the [[A, B], [0, 0]] form is singular by construction
    A, B, _, _ = realise([1.0], [20.0, 1.0])
    m = np.zeros((2, 2))
    m[:1, :1], m[:1, 1] = A, B
    tau = 3.7
    e = expm(m * tau)
    assert e[1, 1] == pytest.approx(1.0, abs=1e-15)
    # Gamma = int_0^tau exp(A s) B ds with A = -1/20, B = 1
    assert e[0, 1] == pytest.approx(20.0 * (1.0 - math.exp(-tau / 20.0)), rel=1e-13)
    assert e[0, 0] == pytest.approx(math.exp(-tau / 20.0), rel=1e-14)


def test_expm_rejects_bad_input():
    with pytest.raises(ValueError, match="square"):
        expm(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        expm(np.array([[np.nan]]))


@pytest.mark.parametrize("num, den", [
    ([1.0], [1.0, 1.0]),
    ([-0.5 * -2.2, -0.5], [24.0, 21.2, 1.0]),
    ([3.0, 2.0, 1.0], [1.0, 5.0, 4.0]),        # biproper
    ([2.5], [1.0]),                              # pure gain
])
def test_realisation_reproduces_frequency_response(num, den):
    A, B, C, D = realise(num, den)
    for w in (0.0, 0.01, 0.3, 4.0):
        s = 1j * w
        expected = np.polyval(num, s) / np.polyval(den, s)
        if A.size:
            got = C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D
        else:
            got = D
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-14)


def test_realise_rejects_improper():
    with pytest.raises(ValueError, match="improper"):
        realise([1.0, 0.0, 0.0], [1.0, 1.0])


ELEMENT_CASES = [(f"{name}-{label}", p) for label, table in (("nominal", NOMINAL), ("real", REAL))
                 for name, p in table.items()] + [
    ("odd-delay-8.53", ElementParameters(-0.5, -2.2, 1.2, 20.0, 8.53)),
    ("odd-delay-1.55", ElementParameters(0.057, 70.0, 1.8, 17.0, 1.55)),
    ("equal-lags", ElementParameters(1.3, -3.0, 5.0, 5.0, 2.345)),
    ("one-lag", ElementParameters(0.8, 2.0, 4.0, 0.0, 0.777)),
]


@pytest.mark.parametrize("H", [0.1, 0.37, 1.3])
@pytest.mark.parametrize("name, p", ELEMENT_CASES, ids=[c[0] for c in ELEMENT_CASES])
def test_step_response_is_exact_at_every_communication_point(name, p, H):
    block = DelayedLTI(*element_transfer_function(p)[:2], p.delay)
    steps = int(round(120.0 / H))
    times = np.arange(steps + 1) * H
    got = np.empty(steps + 1)
    for k in range(steps + 1):
        t = k * H
        if k == 0:
            block.set_input(1.0, t)
        got[k] = block.output()
        if k < steps:
            block.advance(t, (k + 1) * H)
    assert np.max(np.abs(got - sopdt_step(p, times))) < 1e-12


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(0.05, 9.0), st.floats(-2.0, 2.0)), min_size=1, max_size=12),
       st.floats(0.0, 7.3))
def test_arbitrary_switch_times_superpose_steps(switches, delay):
    """Input switches at arbitrary times (not on any grid) and any delay."""
    p = ElementParameters(0.91, -4.8, 3.6, 2.2, delay)
    block = DelayedLTI(*element_transfer_function(p)[:2], delay)
    t, level, events = 0.0, 0.0, []
    for gap, value in switches:
        t += gap
        events.append((t, value - level))
        level = value
    grid = np.linspace(0.0, t + delay + 15.0, 97)
    now, got = 0.0, []
    pending = list(events)
    for point in grid:
        while pending and pending[0][0] <= point:
            switch_time, _ = pending.pop(0)
            block.advance(now, switch_time)
            now = switch_time
            block.set_input(sum(d for s, d in events if s <= switch_time), now)
        block.advance(now, point)
        now = point
        got.append(block.output())
    expected = sum(jump * sopdt_step(p, grid - s) for s, jump in events)
    assert np.max(np.abs(np.array(got) - expected)) < 1e-11


def test_delayed_switch_inside_a_step_matches_scipy():
    """A delayed switch mid-step: compare with scipy's lsim on a fine grid."""
    p = REAL["g22"]
    num, den, delay = element_transfer_function(p)
    block = DelayedLTI(num, den, delay)
    H = 0.37
    block.set_input(0.5, 0.0)
    for k in range(60):
        block.advance(k * H, (k + 1) * H)
    t = np.linspace(0.0, 60 * H, 60 * 370 + 1)
    u = np.where(t >= delay, 0.5, 0.0)
    _, y, _ = scipy.signal.lsim((num, den), u, t, interp=False)
    assert block.output() == pytest.approx(y[-1], abs=1e-9)


def test_state_round_trip_continues_identically():
    p = NOMINAL["g11"]
    a = DelayedLTI(*element_transfer_function(p)[:2], p.delay)
    H = 0.37
    rng = np.random.default_rng(3)
    for k in range(40):
        a.set_input(rng.normal(), k * H)
        a.advance(k * H, (k + 1) * H)
    b = DelayedLTI(*element_transfer_function(p)[:2], p.delay)
    b.from_state(a.to_state())
    for k in range(40, 80):
        u = rng.normal()
        for block in (a, b):
            block.set_input(u, k * H)
            block.advance(k * H, (k + 1) * H)
        assert a.output() == b.output()


@pytest.mark.parametrize("delay", [-1.0, math.nan, math.inf])
def test_invalid_delay_is_refused(delay):
    with pytest.raises(ValueError, match="delay"):
        DelayedLTI([1.0], [1.0, 1.0], delay)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_refused(value):
    block = DelayedLTI([1.0], [1.0, 1.0], 0.5)
    with pytest.raises(ValueError, match="input must be finite"):
        block.set_input(value, 0.0)
