"""Eq. (1) for any stable delayed model, in coefficient form (DESIGN section 13).

``q = e^{-delay s} q_b q_c`` with ``q_b = prod_k (z_k - s)/(conj(z_k) + s)`` over the
right-half-plane zeros of ``N`` and ``q_c = 1/(alpha s + 1)^order``;
``F_y = q/g_n``, ``F_u = q``. Known answers (tables), the section 5 special case
(the paper's g11 and g22), the refusals and the order rule; an invariant test on
random models (hypothesis). scipy is only an oracle here.
"""

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings, strategies as st

from components.runtime.idob import Idob
from components.runtime.idob_design import EQ1, design_eq1, design_idob, lowpass_order
from components.runtime.lti import DelayedLTI, strip_leading_zeros
from components.runtime.plant import NOMINAL, REAL
from eq1_models import MODELS

W = np.concatenate(([0.0], np.logspace(-3, 3, 121)))      # rad/s


def freq(num, den, w=W, delay=0.0):
    s = 1j * np.asarray(w)
    return np.polyval(num, s) / np.polyval(den, s) * np.exp(-delay * s)


def lowpass(alpha, order):
    """``(alpha s + 1)^order`` from its roots."""
    return np.poly(np.full(order, -1.0 / alpha)) * alpha ** order


def at_minus_s(p):
    """``p(-s)``."""
    p = np.asarray(p, float)
    return p * (-1.0) ** np.arange(len(p) - 1, -1, -1)


def model_design(label, alpha=2.0, order=None):
    num, den, delay = MODELS[label][:3]
    return design_eq1(num, den, delay, alpha, order, name=label)


def sorted_roots(zeros):
    return sorted((complex(z) for z in zeros), key=lambda z: (z.real, z.imag))


@pytest.mark.parametrize("alpha", [0.5, 4.0])
@pytest.mark.parametrize("label", list(MODELS))
def test_filters_are_the_known_answers(label, alpha):
    num, den, delay, zeros, degree, b, fy_den_part = MODELS[label]
    d = model_design(label, alpha)
    assert d.order == max(1, degree) and d.delay == delay and d.name == label
    np.testing.assert_allclose(sorted_roots(d.rhp_zeros), sorted_roots(zeros), rtol=1e-12)
    b = np.asarray(b, float)
    low = lowpass(alpha, d.order)
    # F_u = q: q_b normalised to 1 at s = 0, then q_c
    np.testing.assert_allclose(d.fu_num, b / b[-1], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d.fu_den, np.polymul(at_minus_s(b) / b[-1], low), rtol=1e-12, atol=1e-15)
    # F_y = q/g_n = D q_c / (N(0) l(s) r(-s))
    np.testing.assert_array_equal(d.fy_num, den)
    np.testing.assert_allclose(d.fy_den, np.polymul(fy_den_part, low), rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(d.nominal_num_den()[0], strip_leading_zeros(num))


@pytest.mark.parametrize("label", list(MODELS))
def test_allpass_has_unit_gain_and_q_has_unit_static_gain(label):
    alpha = 3.0
    d = model_design(label, alpha)
    q = freq(d.fu_num, d.fu_den, delay=d.delay)
    q_c = 1.0 / (alpha * 1j * W + 1.0) ** d.order
    np.testing.assert_allclose(np.abs(q), np.abs(q_c), rtol=1e-12)
    assert q[0] == pytest.approx(1.0, abs=1e-15)
    # q_b as DESIGN 13 writes it, from the zeros of the table
    s = 1j * W
    q_b = np.prod([(z - s) / (np.conj(z) + s) for z in MODELS[label][3]], axis=0)
    np.testing.assert_allclose(q, np.exp(-d.delay * s) * q_b * q_c, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("label", list(MODELS))
def test_fy_is_stable_and_proper(label):
    d = model_design(label)
    _, poles, _ = scipy.signal.tf2zpk(d.fy_num, d.fy_den)
    assert len(poles) == len(d.fy_den) - 1 and np.all(poles.real < 0.0)
    assert len(d.fy_num) <= len(d.fy_den)
    assert freq(d.fy_num, d.fy_den, [0.0])[0] == pytest.approx(1.0 / freq(*MODELS[label][:2], [0.0])[0],
                                                               rel=1e-14)


@pytest.mark.parametrize("label", list(MODELS))
def test_model_form_estimate_is_zero(label):
    """``q - F_y g_n = 0``: on the nominal plant the estimate vanishes."""
    num, den, delay = MODELS[label][:3]
    d = model_design(label, 1.5)
    residual = freq(d.fu_num, d.fu_den, delay=delay) - freq(d.fy_num, d.fy_den) * freq(num, den, delay=delay)
    assert np.max(np.abs(residual)) < 1e-12
    assert np.max(np.abs(freq(d.fu_num, d.fu_den))) == pytest.approx(1.0)   # q is not 0


@pytest.mark.parametrize("label", list(MODELS))
def test_fy_after_gn_equals_fu_in_time(label):
    """``d_hat = F_y[g_n[u]] - F_u[u]`` stays 0 for a random piecewise-constant u."""
    num, den, delay = MODELS[label][:3]
    d = model_design(label, 1.5)
    cascade = DelayedLTI(np.polymul(d.fy_num, num), np.polymul(d.fy_den, den), delay)
    q = DelayedLTI(d.fu_num, d.fu_den, d.delay)
    u = np.random.default_rng(3).uniform(-1.0, 1.0, 300)
    H, d_hat, q_u = 0.1, [], []
    for k, u_k in enumerate(u):
        for block in (cascade, q):
            block.set_input(u_k, k * H)
            block.advance(k * H, (k + 1) * H)
        d_hat.append(cascade.output() - q.output())
        q_u.append(q.output())
    assert np.max(np.abs(d_hat)) < 1e-12
    assert np.ptp(q_u) > 0.1                               # the filters really moved


@pytest.mark.parametrize("label", ["two real RHP zeros", "complex RHP pair"])
def test_runtime_accepts_a_coefficient_design(label):
    """The Idob runtime on the nominal plant: d_hat = 0, then d_hat -> d for an input step d."""
    num, den, delay = MODELS[label][:3]
    H, d_in = 0.1, 0.3
    for disturbance in (0.0, d_in):
        idob, plant = Idob(model_design(label, 1.0)), DelayedLTI(num, den, delay)
        u0 = np.random.default_rng(5).uniform(-1.0, 1.0, 1500) * (disturbance == 0.0)
        trace = []
        for k in range(1500):
            u, d_hat = idob.evaluate([u0[k], plant.output()])
            trace.append((plant.output(), d_hat))
            idob.do_step(k * H, H, [u0[k], plant.output()])
            plant.set_input(u + disturbance, k * H)
            plant.advance(k * H, (k + 1) * H)
        y, d_hat = np.array(trace).T
        if disturbance == 0.0:
            assert np.max(np.abs(d_hat)) <= 1e-12 and np.ptp(y) > 0.1
        else:
            assert d_hat[-1] == pytest.approx(d_in, rel=1e-6) and abs(y[-1]) < 1e-6


# -- the section 5 special case: the paper's g11 and g22 ----------------------------
def section5(K, zero, T1, T2, alpha, order):
    """DESIGN section 5's closed form, written out (F_y, F_u)."""
    low = np.array([1.0])
    for _ in range(order):
        low = np.polymul(low, [alpha, 1.0])
    fy = (strip_leading_zeros(np.polymul([T1, 1.0], [T2, 1.0])),
          strip_leading_zeros(K * np.polymul([abs(zero), 1.0], low)))
    fu = (np.array([zero, 1.0]), np.polymul([-zero, 1.0], low)) if zero < 0.0 else (np.array([1.0]), low)
    return fy + fu


COEFFICIENT_FORM = {       # (N, D) written out: K (zero s + 1), (T1 s + 1)(T2 s + 1)
    "g11": ([1.1, -0.5], [24.0, 21.2, 1.0]),
    "g22": ([-4.368, 0.91], [7.92, 5.8, 1.0]),
}
FILTERS = ("fy_num", "fy_den", "fu_num", "fu_den")


@pytest.mark.parametrize("order", [None, 2])
@pytest.mark.parametrize("name", ["g11", "g22"])
def test_coefficient_form_equals_the_parameter_form(name, order):
    g, alpha = NOMINAL[name], 5.0
    by_parameters = design_idob(g.K, g.zero, g.T1, g.T2, g.delay, alpha, order)
    by_coefficients = design_eq1(*COEFFICIENT_FORM[name], g.delay, alpha, order, name=name)
    for field in FILTERS:
        np.testing.assert_allclose(getattr(by_coefficients, field), getattr(by_parameters, field),
                                   rtol=1e-12, atol=0.0)
    for got, expected in zip(by_coefficients.nominal_num_den(), by_parameters.nominal_num_den()):
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0.0)
    for num, den in (("fy_num", "fy_den"), ("fu_num", "fu_den")):
        np.testing.assert_allclose(freq(getattr(by_coefficients, num), getattr(by_coefficients, den)),
                                   freq(getattr(by_parameters, num), getattr(by_parameters, den)),
                                   rtol=1e-12)
    assert by_coefficients.rhp_zeros == pytest.approx((-1.0 / g.zero,), rel=1e-14)
    assert by_parameters.K == g.K and by_coefficients.K is None
    assert by_coefficients.order == by_parameters.order == (order or 1)


PAPER_ELEMENTS = [(table, name, order) for table in ("NOMINAL", "REAL") for name in NOMINAL
                  for order in (1, 2, 3) if order >= 2 - int(NOMINAL[name].zero != 0.0)]


@pytest.mark.parametrize("table, name, order", PAPER_ELEMENTS)
def test_parameter_form_is_section5_bit_for_bit(table, name, order):
    g = {"NOMINAL": NOMINAL, "REAL": REAL}[table][name]
    d = design_idob(g.K, g.zero, g.T1, g.T2, g.delay, 20.0, order)
    for field, expected in zip(FILTERS, section5(g.K, g.zero, g.T1, g.T2, 20.0, order)):
        np.testing.assert_array_equal(getattr(d, field), expected)


finite = st.floats(0.05, 40.0)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(K=st.floats(0.01, 10.0).flatmap(lambda k: st.sampled_from([k, -k])),
       zero=st.one_of(st.just(0.0), st.floats(-40.0, -0.05), finite), T1=finite,
       T2=st.one_of(st.just(0.0), finite), alpha=st.floats(0.1, 50.0), extra=st.integers(0, 2))
def test_parameter_form_is_section5_to_round_off(K, zero, T1, T2, alpha, extra):
    order = max(1, 1 + int(T2 != 0.0) - int(zero != 0.0)) + extra
    d = design_idob(K, zero, T1, T2, 1.0, alpha, order)
    for field, expected in zip(FILTERS, section5(K, zero, T1, T2, alpha, order)):
        np.testing.assert_allclose(getattr(d, field), expected, rtol=1e-12, atol=0.0)


# -- refusals ------------------------------------------------------------------------
STABLE = [1.0, 3.0, 2.0]                                   # (s + 1)(s + 2)
REFUSALS = [   # (name, N, D, what the message says after "name: ")
    ("g11", [1.0], [1.0, 1.5, -1.0], "unstable pole s = 0.5 "),
    ("g12", [1.0], [1.0, -0.2, 4.0], "unstable pole s = 0.1 ± 1.9975j "),
    ("g21", [1.0], [1.0, 1.0, 0.0], "the pole s = 0 lies on the imaginary axis"),
    ("g22", [1.0], [1.0, 0.0, 4.0, 0.0], "the pole s = 0 lies on the imaginary axis"),
    ("g11", [1.0, 0.0], STABLE, r"the zero s = 0 lies on the imaginary axis: g_n\(0\) = 0"),
    ("g12", [1.0, 0.0, 4.0], [1.0, 3.0, 3.0, 1.0], "the zero s = 0 ± 2j lies on the imaginary axis"),
    ("g21", [1.0, 2.0, 3.0], [1.0, 1.0], "deg N = 2 > deg D = 1 makes the nominal model improper"),
    ("g22", [1.0], np.poly(-np.arange(1.0, 10.0)), "deg D = 9 exceeds 8"),
    ("g11", [1.0, np.nan], STABLE, r"the numerator N has a non-finite coefficient: \[1.0, nan\]"),
    ("g12", [1.0], [np.inf, 1.0], "the denominator D has a non-finite coefficient"),
    ("g21", [1j, 1.0], STABLE, "the numerator N must be a sequence of real numbers"),
    ("g22", [0.0, 0.0], STABLE, "the numerator N is the zero polynomial"),
    ("g11", [[1.0], [2.0]], STABLE, "the numerator N must be a non-empty 1-D sequence"),
    ("g12", [1.0, 1.0], [2.0, 1.0], "a nominal model of relative degree 0 needs delay > 0"),
]


@pytest.mark.parametrize("name, num, den, message", REFUSALS)
def test_refusals_name_the_model_and_the_root_or_rule(name, num, den, message):
    with pytest.raises(ValueError, match=f"^{name}: {message}"):
        design_eq1(num, den, 0.0, 1.0, name=name)


@pytest.mark.parametrize("changes, message", [
    ({"alpha": 0.0}, "alpha must be > 0"),
    ({"alpha": float("nan")}, "alpha must be a finite number"),
    ({"delay": -1.0}, "delay must be >= 0"),
    ({"delay": True}, "delay must be a finite number"),
    ({"order": 1}, r"order must be >= max\(1, relative degree 2\)"),
    ({"order": 9}, "order must be <= 8"),
    ({"order": 2.5}, "order must be an integer, got 2.5"),
    ({"order": "eq2"}, "order must be an integer, None or 'eq1', got 'eq2'"),
])
def test_invalid_design_parameters_are_refused(changes, message):
    kwargs = dict(num=[1.0], den=[1.0, 3.0, 2.0], delay=1.0, alpha=1.0, order=None, name="g11")
    kwargs.update(changes)
    with pytest.raises(ValueError, match=message):
        design_eq1(**kwargs)


# -- the order rule ------------------------------------------------------------------
@pytest.mark.parametrize("num, den, order, expected", [
    ([1.0], [1.0, 3.0, 2.0], None, 2),                     # relative degree 2
    ([1.0], [1.0, 3.0, 2.0], EQ1, 3),                      # Eq. (1) as printed: deg + 1
    ([1.0], [1.0, 3.0, 2.0], 4, 4),
    ([2.0, 0.5], [3.0, 4.0, 1.0], None, 1),
    ([2.0, 0.5], [3.0, 4.0, 1.0], "eq1", 2),
    ([1.0, 1.0], [2.0, 1.0], None, 1),                     # relative degree 0: at least 1
    ([1.0, 1.0], [2.0, 1.0], EQ1, 1),
    ([1.0], np.poly(-np.arange(1.0, 9.0)), None, 8),
])
def test_order_rule(num, den, order, expected):
    d = design_eq1(num, den, 1.0, 2.0, order)
    assert d.order == expected
    assert len(d.fu_den) - len(d.fu_num) == expected       # the low-pass really has that order
    assert len(d.fy_den) - len(d.fy_num) == expected - (len(den) - len(num))


def test_order_rule_refuses_eq1_above_the_bound():
    with pytest.raises(ValueError, match="order must be <= 8, got 9"):
        design_eq1([1.0], np.poly(-np.arange(1.0, 9.0)), 1.0, 2.0, EQ1)
    assert lowpass_order(8) == 8 and lowpass_order(0) == 1 and lowpass_order(3, EQ1) == 4


def test_parameter_form_selects_eq1_order():
    g = NOMINAL["g11"]
    assert design_idob(g.K, g.zero, g.T1, g.T2, g.delay, 5.0, EQ1).order == 2


# -- invariants on random models -----------------------------------------------------
real_roots = st.lists(st.sampled_from([0.3, 0.7, 1.3, 2.1, 3.4, 5.0]), unique=True, max_size=3)
pair_roots = st.lists(st.sampled_from([(0.4, 0.6), (1.1, 1.7), (2.5, 3.0), (0.9, 2.2)]),
                      unique=True, max_size=2)


def polynomial(real, pairs, signs):
    p = np.array([1.0])
    for r, sign in zip(real, signs):
        p = np.polymul(p, [1.0, -sign * r])
    for (re, im), sign in zip(pairs, signs[len(real):]):
        p = np.polymul(p, [1.0, -2.0 * sign * re, re * re + im * im])
    return p


@settings(max_examples=80, deadline=None, derandomize=True)
@given(poles=st.tuples(real_roots, pair_roots), zeros=st.tuples(real_roots, pair_roots),
       signs=st.lists(st.sampled_from([-1.0, 1.0]), min_size=5, max_size=5),
       gain=st.sampled_from([-2.5, 0.3, 4.0]), alpha=st.sampled_from([0.2, 1.0, 7.0]))
def test_invariants_on_random_stable_models(poles, zeros, signs, gain, alpha):
    """|q_b| = 1, q(0) = 1, q = F_y g_n, F_y stable and proper; signs[k] > 0: zero k in the RHP."""
    den = polynomial(*poles, [-1.0] * 5) * 1.7
    num = gain * polynomial(*zeros, signs)
    if len(num) > len(den) or len(den) == 1:
        return
    d = design_eq1(num, den, 0.4, alpha)
    multiplicity = [1] * len(zeros[0]) + [2] * len(zeros[1])
    n_rhp = sum(m for m, sign in zip(multiplicity, signs) if sign > 0)
    assert len(d.rhp_zeros) == n_rhp and all(complex(z).real > 0 for z in d.rhp_zeros)
    q = freq(d.fu_num, d.fu_den, delay=0.4)
    scale = np.abs(q) + 1e-300
    np.testing.assert_allclose(np.abs(q), np.abs(1.0 / (alpha * 1j * W + 1.0) ** d.order), rtol=1e-9)
    assert np.max(np.abs(q - freq(d.fy_num, d.fy_den) * freq(num, den, delay=0.4)) / scale) < 1e-9
    assert q[0] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.roots(d.fy_den).real < 0.0) and len(d.fy_num) <= len(d.fy_den)


def test_a_filter_refused_from_coefficients_names_them():
    """The runtime's refusal of a coefficient-form design names its parameters, not K."""
    design = design_eq1([1e300, 1.0], [1e-300, 1.0, 1.0], 0.5, alpha=5.0, name="g")
    with pytest.raises(ValueError, match=r"from nominal_num, nominal_den and delay = 0\.5: "
                                         r".*overflows"):
        Idob(design)
