"""Idob design against the paper's design case and Eq. (1); the sampled runtime (DESIGN section 5)."""

import math

import numpy as np
import pytest

from components.runtime.idob import INTERFACE, Idob, design_idob, relative_degree
from components.runtime.lti import DelayedLTI
from components.runtime.plant import NOMINAL, element_transfer_function


def normalised(num, den):
    num, den = np.asarray(num, float), np.asarray(den, float)
    return num / den[0], den / den[0]


def freq(num, den, w, delay=0.0):
    s = 1j * w
    return np.polyval(num, s) / np.polyval(den, s) * np.exp(-delay * s)


# the paper's design case, Section IV
PAPER_FY = {
    "g11": lambda a: (-2.0 * np.polymul([1.2, 1.0], [20.0, 1.0]), np.polymul([2.2, 1.0], [a, 1.0])),
    "g22": lambda a: (np.polymul([3.6, 1.0], [2.2, 1.0]), 0.91 * np.polymul([4.8, 1.0], [a, 1.0])),
}
PAPER_Q = {
    "g11": lambda a: ([-2.2, 1.0], np.polymul([2.2, 1.0], [a, 1.0]), 8.5),
    "g22": lambda a: ([-4.8, 1.0], np.polymul([4.8, 1.0], [a, 1.0]), 0.8),
}


def nominal_design(name, alpha, order=None):
    g = NOMINAL[name]
    return design_idob(g.K, g.zero, g.T1, g.T2, g.delay, alpha, order)


@pytest.mark.parametrize("alpha", [0.5, 5.0, 20.0])
@pytest.mark.parametrize("name", ["g11", "g22"])
def test_filters_equal_the_paper_design_case(name, alpha):
    d = nominal_design(name, alpha)
    assert d.order == 1
    got = normalised(d.fy_num, d.fy_den)
    expected = normalised(*PAPER_FY[name](alpha))
    for g, e in zip(got, expected):
        np.testing.assert_allclose(g, e, rtol=1e-14)
    q_num, q_den, q_delay = PAPER_Q[name](alpha)
    for g, e in zip(normalised(d.fu_num, d.fu_den), normalised(q_num, q_den)):
        np.testing.assert_allclose(g, e, rtol=1e-14)
    assert d.delay == q_delay


EQ1_CASES = [(name, order) for name in ("g11", "g12", "g21", "g22") for order in (1, 2, 3)
             if order >= relative_degree(*[getattr(NOMINAL[name], f) for f in ("K", "zero", "T1", "T2")])]


@pytest.mark.parametrize("name, order", EQ1_CASES)
def test_q_is_eq1_and_fy_times_gn_is_q(name, order):
    g = NOMINAL[name]
    alpha = 3.0
    d = design_idob(g.K, g.zero, g.T1, g.T2, g.delay, alpha, order)
    num, den, delay = element_transfer_function(g)
    for w in (0.0, 1e-3, 0.05, 0.7, 9.0):
        s = 1j * w
        allpass = np.prod([(z - s) / (z + s) for z in d.rhp_zeros]) if d.rhp_zeros else 1.0
        eq1 = np.exp(-g.delay * s) * allpass / (alpha * s + 1.0) ** order
        q = freq(d.fu_num, d.fu_den, w, d.delay)
        assert q == pytest.approx(eq1, rel=1e-12, abs=1e-15)
        assert freq(d.fy_num, d.fy_den, w) * freq(num, den, w, delay) == \
            pytest.approx(q, rel=1e-12, abs=1e-15)


def test_eq1_order_deg_plus_one_is_selectable():
    d = nominal_design("g11", 5.0, order=2)   # Eq. (1) as printed: deg(g) + 1
    assert d.order == 2 and len(d.fu_den) == 4  # (2.2 s + 1)(5 s + 1)^2


@pytest.mark.parametrize("changes, message", [
    ({"alpha": 0.0}, "alpha must be > 0"),
    ({"alpha": -1.0}, "alpha must be > 0"),
    ({"K": 0.0}, "K must be nonzero"),
    ({"order": 0}, "order must be >= max\\(1, relative degree 1\\)"),
    ({"T1": -1.0}, "T1 must be >= 0"),
    ({"T2": -0.1}, "T2 must be >= 0"),
    ({"delay": -2.0}, "delay must be >= 0"),
    ({"alpha": math.nan}, "alpha must be a finite number"),
    ({"zero": 0.0, "order": 1}, "order must be >= max\\(1, relative degree 2\\)"),
    ({"order": 1.5}, "order must be an integer"),
])
def test_invalid_designs_name_the_parameter_and_rule(changes, message):
    g = NOMINAL["g11"]
    kwargs = dict(K=g.K, zero=g.zero, T1=g.T1, T2=g.T2, delay=g.delay, alpha=5.0, order=None)
    kwargs.update(changes)
    with pytest.raises(ValueError, match=message):
        design_idob(**kwargs)


def test_interface_parameters_refuse_invalid_design():
    with pytest.raises(ValueError, match="alpha must be > 0"):
        Idob.from_parameters({"alpha": -3.0})
    with pytest.raises(ValueError, match="u_min must be <= u_max"):
        Idob.from_parameters({"u_min": 1.0, "u_max": -1.0})


def run_siso(name, H, steps, u0_of_k, d_in=0.0, sample_time=0.0, alpha=5.0, plant=None):
    """Idob on a SISO plant (the nominal element unless given)."""
    g = NOMINAL[name]
    plant_params = plant or g
    num, den, delay = element_transfer_function(plant_params)
    process = DelayedLTI(num, den, delay)
    idob = Idob(design_idob(g.K, g.zero, g.T1, g.T2, g.delay, alpha), sample_time)
    trace = []
    for k in range(steps):
        t = k * H
        y = process.output()
        u0 = u0_of_k(k)
        u, d_hat = idob.evaluate([u0, y])
        trace.append((t, u0, y, u, d_hat))
        idob.do_step(t, H, [u0, y])
        process.set_input(u + d_in, t)
        process.advance(t, t + H)
    return np.array(trace)


@pytest.mark.parametrize("sample_time", [0.0, 1.0])
@pytest.mark.parametrize("H", [0.1, 0.37])
@pytest.mark.parametrize("name", ["g11", "g22"])
def test_nominal_plant_gives_zero_estimate_for_any_u0(name, H, sample_time):
    rng = np.random.default_rng(7)
    u0 = rng.uniform(-1.0, 1.0, size=600)
    # new random values every step, with long holds mixed in
    trace = run_siso(name, H, 600, lambda k: u0[k if k % 100 < 50 else k // 50], sample_time=sample_time)
    assert np.max(np.abs(trace[:, 4])) <= 1e-12
    assert np.max(np.abs(trace[:, 2])) > 0.05  # the plant really moved


@pytest.mark.parametrize("name, d", [("g11", 0.3), ("g22", -0.2)])
def test_input_step_disturbance_is_estimated(name, d):
    trace = run_siso(name, 0.1, 4000, lambda k: 0.0, d_in=d)
    assert trace[-1, 4] == pytest.approx(d, abs=1e-6)
    assert trace[-1, 3] == pytest.approx(-d, abs=1e-6)  # u cancels it
    assert abs(trace[-1, 2]) < 1e-6                     # and y returns to 0


def test_disabled_idob_passes_u0_and_keeps_estimating():
    g = NOMINAL["g11"]
    idob = Idob.from_parameters({"enabled": False, "alpha": 2.0})
    process = DelayedLTI(*element_transfer_function(g)[:2], g.delay)
    for k in range(3000):
        t = k * 0.1
        y = process.output()
        u, d_hat = idob.evaluate([0.25, y])
        assert u == 0.25
        idob.do_step(t, 0.1, [0.25, y])
        process.set_input(u + 0.1, t)
        process.advance(t, t + 0.1)
    assert d_hat == pytest.approx(0.1, abs=1e-6)


def test_saturation_limits_u():
    idob = Idob.from_parameters({"u_min": -0.05, "u_max": 0.02})
    assert idob.evaluate([1.0, 0.0])[0] == 0.02
    assert idob.evaluate([-1.0, 0.0])[0] == -0.05


def test_sampled_idob_holds_between_samples():
    """Ts = 1, H = 0.3: samples at 0, 1.2, 2.1, 3.0, ... (first point at or after j*Ts)."""
    idob = Idob.from_parameters({"sample_time": 1.0, "alpha": 1.0})
    sampled_at = []
    for k in range(12):
        t = k * 0.3
        y = 0.1 * (k + 1)
        before = idob.held
        u, d_hat = idob.evaluate([0.0, y])
        idob.do_step(t, 0.3, [0.0, y])
        if idob.held != before:
            sampled_at.append(round(t, 10))
        else:
            assert (u, d_hat) == before
    assert sampled_at == [0.0, 1.2, 2.1, 3.0]


@pytest.mark.parametrize("signal, inputs", [("u0", [math.nan, 0.0]), ("y", [0.0, math.inf]),
                                            ("y", [0.0, -math.inf])])
def test_non_finite_inputs_are_refused(signal, inputs):
    idob = Idob.from_parameters()
    with pytest.raises(ValueError, match=f"input {signal} must be finite"):
        idob.evaluate(inputs)
    with pytest.raises(ValueError, match=f"input {signal} must be finite"):
        idob.do_step(0.0, 0.1, inputs)


def test_state_round_trip():
    rng = np.random.default_rng(1)
    a = Idob.from_parameters({"sample_time": 0.5})
    for k in range(50):
        a.do_step(k * 0.1, 0.1, [rng.normal(), rng.normal()])
    b = Idob.from_parameters({"sample_time": 0.5})
    b.from_state(a.to_state())
    for k in range(50, 120):
        inputs = [rng.normal(), rng.normal()]
        assert a.evaluate(inputs) == b.evaluate(inputs)
        a.do_step(k * 0.1, 0.1, inputs)
        b.do_step(k * 0.1, 0.1, inputs)


def test_interface_declares_feedthrough():
    deps = {p.name: set(p.depends_on) for p in INTERFACE.outputs}
    assert deps == {"u": {"u0", "y"}, "d_hat": {"u0", "y"}}


def analytic_response(p, t_grid, u_of_step, H):
    """Plant output by superposing analytic step responses (independent of DelayedLTI).

    The input held at ``u_k`` from ``k H`` on is the sum of steps ``u_k - u_(k-1)`` at
    ``k H`` (``u_(-1) = 0``): ``y(t) = sum_k (u_k - u_(k-1)) step(t - k H)``, one matrix
    of step responses (a row per time, a column per step) times the changes.
    """
    from conftest import sopdt_step
    t_grid = np.asarray(t_grid, float)
    changes = np.diff(np.asarray(u_of_step, float), prepend=0.0)
    if not changes.size:
        return np.zeros(len(t_grid))
    return sopdt_step(p, t_grid[:, None] - np.arange(changes.size) * H) @ changes


@pytest.mark.parametrize("name, H", [("g11", 0.1), ("g22", 0.37)])
def test_estimate_is_zero_on_an_independently_computed_nominal_plant(name, H):
    """The plant here is an analytic superposition, not the observer's own model code."""
    g = NOMINAL[name]
    idob = Idob(design_idob(g.K, g.zero, g.T1, g.T2, g.delay, 5.0))
    rng = np.random.default_rng(4)
    steps = 400
    levels = rng.uniform(-1, 1, size=steps)
    u0 = np.where(np.arange(steps) % 5 < 2, levels, np.repeat(levels[::5], 5)[:steps])
    t = np.arange(steps) * H
    sent, d_hats = [], []
    for k in range(steps):
        # the plant output at t_k only needs the inputs sent before t_k
        y_k = analytic_response(g, t[k:k + 1], sent, H)[0] if sent else 0.0
        u, d_hat = idob.evaluate([u0[k], y_k])
        idob.do_step(t[k], H, [u0[k], y_k])
        sent.append(u)
        d_hats.append(d_hat)
    assert np.max(np.abs(d_hats)) < 1e-12
    assert np.ptp(analytic_response(g, t, sent, H)) > 0.02   # the plant really moved


def test_estimate_follows_q_during_the_transient():
    """Input step d on the nominal plant: d_hat(t) = q_step(t) d up to O(H)."""
    import scipy.signal
    g = NOMINAL["g22"]
    d, H, alpha = 0.2, 0.01, 3.0
    design = design_idob(g.K, g.zero, g.T1, g.T2, g.delay, alpha)
    trace = run_siso("g22", H, 3000, lambda k: 0.0, d_in=d, alpha=alpha)
    t = trace[:, 0]
    _, q_step = scipy.signal.step((design.fu_num, design.fu_den), T=t)
    lag = int(round(g.delay / H))                     # the delay is 80 steps
    expected = np.concatenate((np.zeros(lag), q_step[:len(t) - lag])) * d
    assert np.max(np.abs(trace[:, 4] - expected)) < 0.02 * d
    mid = (t > g.delay + 1.0) & (t < g.delay + 4.0)
    assert np.min(np.abs(expected[mid])) > 0.05 * d   # really mid-transient


def test_biproper_nominal_model_without_delay_is_refused():
    with pytest.raises(ValueError, match="relative degree 0 needs delay > 0"):
        design_idob(1.0, 2.0, 3.0, 0.0, 0.0, 1.0)
