"""Mamdani engine and fuzzy PI against hand-computed centroids and scikit-fuzzy (DESIGN section 6)."""

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from components.runtime.fuzzy_engine import (INFERENCES, MamdaniSystem, Triangle,
                                            clipped_centroid, scaled_centroid)
from components.runtime.fuzzy_rules import (FIG5_TERMS, PI_OUTPUT_TERMS, PI_RULES, PI_SYSTEM,
                                           PI_SYSTEMS, PI_TERMS, PI_UNIVERSES, TABLE_II,
                                           pi_system, table_ii_system)
from components.runtime.fuzzy_pi import FuzzyPI

# (E, DE) -> dU worked out by hand: the aggregate is piecewise linear
HAND_CENTROIDS = [
    (0.0, 0.0, Fraction(0)),        # Z fires alone
    (1.0, 1.0, Fraction(2, 3)),     # P fires alone: centroid of (0, 1, 1)
    (-1.0, -1.0, Fraction(-2, 3)),
    (1.0, 0.0, Fraction(2, 3)),     # (P, Z) -> P
    (1.0, -1.0, Fraction(0)),       # (P, N) -> Z
    (0.5, 0.0, Fraction(5, 42)),    # Z and P clipped at 1/2: area 7/8, moment 5/48
    (0.5, 0.5, Fraction(5, 42)),    # Z and P again clipped at 1/2
    (0.5, -0.5, Fraction(0)),       # N, Z, P all at 1/2: symmetric
    (0.0, -0.5, Fraction(-5, 42)),
]


@pytest.mark.parametrize("E, DE, expected", HAND_CENTROIDS)
def test_hand_computed_centroids(E, DE, expected):
    assert PI_SYSTEM(E, DE) == pytest.approx(float(expected), abs=1e-15)


def test_single_clipped_triangle_centroid():
    # (0, 1, 3) clipped at 1/2: y on [0, 1/2], 1/2 on [1/2, 2], (3 - y)/2 on [2, 3]
    area = Fraction(1, 8) + Fraction(3, 4) + Fraction(1, 4)
    moment = Fraction(1, 24) + Fraction(15, 16) + Fraction(7, 12)
    got = clipped_centroid([Triangle(0.0, 1.0, 3.0)], [0.5], (0.0, 3.0))
    assert got == pytest.approx(float(moment / area), rel=1e-14)  # 25/18


def test_pi_rule_table_is_the_papers():
    table = [[PI_RULES[(e, de)] for de in "NZP"] for e in "NZP"]
    assert table == [["N", "N", "Z"], ["N", "Z", "P"], ["Z", "P", "P"]]


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_odd_symmetry(E, DE):
    assert PI_SYSTEM(-E, -DE) == pytest.approx(-PI_SYSTEM(E, DE), abs=1e-14)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_output_inside_the_output_universe(E, DE):
    assert -2.0 / 3.0 - 1e-15 <= PI_SYSTEM(E, DE) <= 2.0 / 3.0 + 1e-15


def skfuzzy_pi(points=2001):
    skfuzzy = pytest.importorskip("skfuzzy")
    from skfuzzy import control as ctrl
    universe = np.linspace(-1.0, 1.0, points)
    e, de = ctrl.Antecedent(universe, "E"), ctrl.Antecedent(universe, "DE")
    du = ctrl.Consequent(universe, "dU")
    for var in (e, de, du):
        for name, tri in PI_TERMS.items():
            var[name] = skfuzzy.trimf(universe, [tri.a, tri.b, tri.c])
    rules = [ctrl.Rule(e[a] & de[b], du[c]) for (a, b), c in PI_RULES.items()]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def test_agrees_with_scikit_fuzzy_over_a_grid():
    sim = skfuzzy_pi()
    grid = np.linspace(-0.95, 0.95, 9)
    worst = 0.0
    for E in grid:
        for DE in grid:
            sim.input["E"], sim.input["DE"] = E, DE
            sim.compute()
            worst = max(worst, abs(sim.output["dU"] - PI_SYSTEM(E, DE)))
    assert worst < 1e-3


@pytest.mark.parametrize("rule_set", sorted(TABLE_II))
def test_table_ii_is_reproduced_at_the_term_peaks(rule_set):
    system = table_ii_system(rule_set)
    ore, water, product = (FIG5_TERMS[k] for k in ("ore_size", "feed_water", "product_size"))
    for water_term, row in TABLE_II[rule_set].items():
        for ore_term, consequent in zip(ore, row):
            got = system(ore[ore_term].b, water[water_term].b)
            assert got == pytest.approx(product[consequent].centroid, abs=1e-14), \
                (rule_set, ore_term, water_term)


def test_paper_example_rules_are_in_table_ii():
    system = table_ii_system("EXACT SIZE")
    assert system.rules[("MEDIUM", "SMALL")] == "SMALL"   # ore medium, water small -> small
    assert system.rules[("HIGH", "SMALL")] == "MEDIUM"    # ore large, water small -> medium


@pytest.mark.parametrize("rules, message", [
    ({("N",): "Z"}, "one term per input"),
    ({("N", "X"): "Z"}, "no term 'X'"),
    ({("N", "N"): "Q"}, "output has no term 'Q'"),
])
def test_bad_rule_tables_are_refused(rules, message):
    with pytest.raises(ValueError, match=message):
        MamdaniSystem([PI_TERMS, PI_TERMS], PI_TERMS, rules, (-1.0, 1.0))


def test_no_rule_firing_is_an_error():
    system = MamdaniSystem([{"A": Triangle(0.0, 0.5, 1.0)}], {"B": Triangle(0.0, 0.5, 1.0)},
                           {("A",): "B"}, (0.0, 1.0))
    with pytest.raises(ValueError, match="no rule fires"):
        system(2.0)


def test_fuzzy_pi_increments_by_hand():
    pi = FuzzyPI(GE=2.0, GCE=1.0, GU=0.1, sample_time=0.0, u_start=0.3)
    r, ys = 1.0, [0.75, 0.5, 1.5]
    # sample 0: e = .25, de = 0 -> E = .5, DE = 0
    expected = 0.3 + 0.1 * PI_SYSTEM(0.5, 0.0)
    assert pi.evaluate([r, ys[0]])[0] == pytest.approx(expected, abs=1e-15)
    pi.do_step(0.0, 1.0, [r, ys[0]])
    # sample 1: e = .5, de = .25 -> E = 1, DE = .25
    expected += 0.1 * PI_SYSTEM(1.0, 0.25)
    assert pi.evaluate([r, ys[1]])[0] == pytest.approx(expected, abs=1e-15)
    pi.do_step(1.0, 1.0, [r, ys[1]])
    # sample 2: e = -.5, de = -1 -> E = -1, DE = -1 (clipped)
    expected += 0.1 * PI_SYSTEM(-1.0, -1.0)
    assert pi.evaluate([r, ys[2]])[0] == pytest.approx(expected, abs=1e-15)


def test_fuzzy_pi_saturates_and_holds_between_samples():
    pi = FuzzyPI(GE=10.0, GCE=10.0, GU=0.05, sample_time=2.0, u_min=-0.2, u_max=0.08)
    values = []
    for k in range(10):
        t = k * 0.7
        values.append(pi.evaluate([1.0, 0.0])[0])
        pi.do_step(t, 0.7, [1.0, 0.0])
    # E = 1, DE = 0 after the first sample: dU = 2/3 at each sample;
    # samples at t = 0, 2.1, 4.2, 6.3 (the first points at or after 0, 2, 4, 6)
    step = 0.05 * 2.0 / 3.0
    assert values[:6] == pytest.approx([step] * 3 + [2 * step] * 3, abs=1e-15)
    assert values[6:] == [0.08] * 4   # the third sample hits u_max
    assert pi.clock.next_index == 4


@pytest.mark.parametrize("signal, inputs", [("r", [math.nan, 0.0]), ("y", [0.0, math.inf])])
def test_fuzzy_pi_refuses_non_finite_inputs(signal, inputs):
    with pytest.raises(ValueError, match=f"input {signal} must be finite"):
        FuzzyPI(1.0, 1.0, 1.0).evaluate(inputs)


def test_fuzzy_pi_refuses_non_finite_gain():
    with pytest.raises(ValueError, match="GU must be finite"):
        FuzzyPI.from_parameters({"GU": math.nan})


# -- output span and inference (DESIGN section 6: output_span, inference) ---------------------
MODES = [(1, 0), (1, 1), (2, 0), (2, 1)]
MODE_IDS = [f"span{s}-{INFERENCES[i]}" for s, i in MODES]

# (span, inference, E, DE) -> dU worked out by hand
HAND_MODE_CENTROIDS = [
    (1, 1, 0.5, 0.0, Fraction(2, 9)),     # W_Z = W_P = 1/2: (1/2 * 1/3) / (1/2 + 1/2 * 1/2)
    (1, 1, 0.5, 0.5, Fraction(2, 5)),     # W_Z = 1/4, W_P = 3/4: (3/4 * 1/3) / (1/4 + 3/8)
    (1, 1, 1.0, 1.0, Fraction(2, 3)),     # P alone: the shoulder's centroid
    (1, 1, 0.5, -0.5, Fraction(0)),
    (2, 0, 0.5, 0.0, Fraction(1, 2)),     # area 5/4, moment 5/8
    (2, 0, 1.0, 0.0, Fraction(1)),        # P alone: the full triangle's centroid
    (2, 0, 0.5, -0.5, Fraction(0)),       # N, Z, P all at 1/2: symmetric
    (2, 0, -1.0, -1.0, Fraction(-1)),
    (2, 1, 0.5, 0.5, Fraction(3, 4)),     # E + DE - E DE
    (2, 1, -0.25, 0.5, Fraction(1, 4)),   # E + DE where E DE < 0
    (2, 1, 0.3, 0.0, Fraction(3, 10)),
    (2, 1, 1.0, -1.0, Fraction(0)),
]


@pytest.mark.parametrize("span, inference, E, DE, expected", HAND_MODE_CENTROIDS)
def test_hand_computed_centroids_of_every_mode(span, inference, E, DE, expected):
    assert pi_system(span, inference)(E, DE) == pytest.approx(float(expected), abs=1e-15)


def test_paper_mode_is_the_default_and_unchanged():
    assert pi_system() is PI_SYSTEM and PI_SYSTEMS[(1, 0)] is PI_SYSTEM
    assert PI_SYSTEM.inference == "min-max" and PI_SYSTEM.universe == (-1.0, 1.0)
    assert PI_SYSTEM.output_terms == PI_TERMS


def tri_np(y, tri):
    """Membership of a triangle (shoulders included) on an array, independent of the engine."""
    a, b, c = tri.a, tri.b, tri.c
    rise = np.ones_like(y) if b == a else (y - a) / (b - a)
    fall = np.ones_like(y) if c == b else (c - y) / (c - b)
    return np.where((y >= a) & (y <= c), np.clip(np.minimum(rise, fall), 0.0, 1.0), 0.0)


def rule_strengths(E, DE, inference):
    """(strength, consequent) of each rule; plain Python, independent of the engine."""
    def mu(x, name):
        return {"N": min(max(-x, 0.0), 1.0), "Z": max(0.0, 1.0 - abs(x)),
                "P": min(max(x, 0.0), 1.0)}[name]
    combine = min if inference == 0 else (lambda p, q: p * q)
    return [(combine(mu(E, e), mu(DE, de)), out) for (e, de), out in PI_RULES.items()]


def aggregate(term_mus, E, DE, inference):
    """The aggregated output set from each output term's membership array ``term_mus``.

    min-max: max over the rules of the clipped terms; product-sum: sum of the
    scaled terms (rules with one consequent add up, so each term is scaled once).
    """
    strength = dict.fromkeys(term_mus, 0.0)
    for w, out in rule_strengths(E, DE, inference):
        strength[out] = max(strength[out], w) if inference == 0 else strength[out] + w
    total = np.zeros_like(next(iter(term_mus.values())))
    for name, mu in term_mus.items():
        if inference == 0:
            np.maximum(total, np.minimum(strength[name], mu), out=total)
        else:
            total += strength[name] * mu
    return total


POINTS = [(0.0, 0.0), (0.5, 0.0), (0.37, -0.81), (-0.66, 0.12), (0.9, 0.9), (0.2, 0.45),
          (-1.0, 0.3), (0.05, -0.02), (0.73, 0.28)]


@pytest.mark.parametrize("span, inference", MODES, ids=MODE_IDS)
def test_exact_centroids_against_dense_trapezoid_integration(span, inference):
    lo, hi = PI_UNIVERSES[span]
    y = np.linspace(lo, hi, 2_000_001)
    system = pi_system(span, inference)
    term_mus = {name: tri_np(y, tri) for name, tri in PI_OUTPUT_TERMS[span].items()}
    for E, DE in POINTS:
        mu = aggregate(term_mus, E, DE, inference)
        dense = np.trapezoid(y * mu, y) / np.trapezoid(mu, y)
        assert system(E, DE) == pytest.approx(dense, abs=1e-11), (E, DE)


@pytest.mark.parametrize("span, inference", MODES, ids=MODE_IDS)
def test_exact_centroids_against_scikit_fuzzy_defuzz(span, inference):
    """skfuzzy.defuzz (centroid) of the aggregate built from skfuzzy's trimf.

    skfuzzy's centroid is exact for the sampled piecewise-linear set; POINTS
    are multiples of 0.01, so every corner of the aggregate (term corners,
    clip points, crossings of slope-1 edges) is on the grid of step 0.001 or
    0.0005, and the two agree to rounding in both modes.
    """
    skfuzzy = pytest.importorskip("skfuzzy")
    lo, hi = PI_UNIVERSES[span]
    y = np.linspace(lo, hi, 4001)
    system = pi_system(span, inference)

    term_mus = {name: skfuzzy.trimf(y, [tri.a, tri.b, tri.c])
                for name, tri in PI_OUTPUT_TERMS[span].items()}
    for E, DE in POINTS:
        theirs = skfuzzy.defuzz(y, aggregate(term_mus, E, DE, inference), "centroid")
        assert system(E, DE) == pytest.approx(theirs, abs=1e-12), (E, DE)


@pytest.mark.parametrize("span", [1, 2])
def test_min_max_agrees_with_the_scikit_fuzzy_control_api(span):
    """The control API has min implication and max aggregation only: mode 0 of both spans."""
    skfuzzy = pytest.importorskip("skfuzzy")
    from skfuzzy import control as ctrl
    inputs = np.linspace(-1.0, 1.0, 2001)
    e, de = ctrl.Antecedent(inputs, "E"), ctrl.Antecedent(inputs, "DE")
    du = ctrl.Consequent(np.linspace(*PI_UNIVERSES[span], 2000 * span + 1), "dU")
    for var, terms in ((e, PI_TERMS), (de, PI_TERMS), (du, PI_OUTPUT_TERMS[span])):
        for name, tri in terms.items():
            var[name] = skfuzzy.trimf(var.universe, [tri.a, tri.b, tri.c])
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(
        [ctrl.Rule(e[a] & de[b], du[c]) for (a, b), c in PI_RULES.items()]), cache=False)
    system = pi_system(span, 0)
    for E, DE in POINTS[1:]:
        sim.input["E"], sim.input["DE"] = E, DE
        sim.compute()
        assert sim.output["dU"] == pytest.approx(system(E, DE), abs=1e-3), (E, DE)


@pytest.mark.parametrize("inference", [0, 1], ids=INFERENCES)
def test_span_1_as_full_triangles_cut_by_the_universe_is_the_same(inference):
    full = PI_OUTPUT_TERMS[2]
    cut = MamdaniSystem([PI_TERMS, PI_TERMS], full, PI_RULES, (-1.0, 1.0), INFERENCES[inference])
    for E, DE in POINTS:
        assert cut(E, DE) == pytest.approx(pi_system(1, inference)(E, DE), abs=1e-15)


@pytest.mark.parametrize("tri, universe, area, moment", [
    (Triangle(0.0, 1.0, 3.0), (0.0, 3.0), Fraction(3, 2), Fraction(2)),
    (Triangle(-2.0, -1.0, 0.0), (-1.0, 1.0), Fraction(1, 2), Fraction(-1, 3)),   # cut at -1
    (Triangle(-1.0, -1.0, 0.0), (-1.0, 1.0), Fraction(1, 2), Fraction(-1, 3)),   # the shoulder
    (Triangle(-1.0, 0.0, 1.0), (-0.5, 2.0), Fraction(7, 8), Fraction(1, 8) - Fraction(1, 24)),
    (Triangle(0.0, 1.0, 2.0), (-2.0, 2.0), Fraction(1), Fraction(1)),
    (Triangle(3.0, 4.0, 5.0), (-2.0, 2.0), Fraction(0), Fraction(0)),            # outside
])
def test_term_integrals_within_the_universe(tri, universe, area, moment):
    got = tri.integrals(*universe)
    assert got == pytest.approx((float(area), float(moment)), abs=1e-15)


def test_product_sum_no_rule_firing_is_an_error():
    system = MamdaniSystem([{"A": Triangle(0.0, 0.5, 1.0)}], {"B": Triangle(0.0, 0.5, 1.0)},
                           {("A",): "B"}, (0.0, 1.0), "product-sum")
    with pytest.raises(ValueError, match="no rule fires"):
        system(2.0)
    with pytest.raises(ValueError, match="no rule fires"):
        scaled_centroid([(1.0, 0.5)], [0.0])


def test_unknown_inference_and_mode_are_refused():
    with pytest.raises(ValueError, match="inference must be one of"):
        MamdaniSystem([PI_TERMS], PI_TERMS, {("N",): "N"}, (-1.0, 1.0), "max-product")
    with pytest.raises(ValueError, match="output_span must be one of"):
        pi_system(3, 0)
    with pytest.raises(ValueError, match="inference must be one of"):
        pi_system(1, 2)


unit = st.floats(-1.0, 1.0)


@settings(max_examples=300, deadline=None)
@given(unit, unit)
def test_span_2_product_sum_is_the_weighted_average_of_the_rule_centroids(E, DE):
    system = pi_system(2, 1)
    assert system(E, 0.0) == pytest.approx(E, abs=1e-12)
    centroids = {name: tri.centroid for name, tri in PI_OUTPUT_TERMS[2].items()}
    strengths = rule_strengths(E, DE, 1)
    average = sum(w * centroids[out] for w, out in strengths) / sum(w for w, _ in strengths)
    assert system(E, DE) == pytest.approx(average, abs=1e-12)
    # which is bilinear: E + DE - E DE (sgn E + sgn DE) / 2
    bilinear = E + DE - E * DE * (np.sign(E) + np.sign(DE)) / 2
    assert system(E, DE) == pytest.approx(bilinear, abs=1e-12)


@pytest.mark.parametrize("span, inference", MODES, ids=MODE_IDS)
@settings(max_examples=100, deadline=None)
@given(E=unit, DE=unit)
def test_odd_symmetry_of_every_mode(span, inference, E, DE):
    system = pi_system(span, inference)
    assert system(-E, -DE) == pytest.approx(-system(E, DE), abs=1e-14)


# f(E, 0) in closed form on [0, E_max] (the surfaces are odd): the cut through the origin
AXIS_CUTS = [
    (1, 0, lambda E: (E**2 / 2 - E**3 / 6) / (1 - E**2 / 2), 0.5),   # ~ E^2/2: no gain
    (1, 1, lambda E: 2 * E / (3 * (2 - E)), 1.0),                     # slope 1/3
    (2, 0, lambda E: (3 * E - E**2) / (2 * (1 + E - E**2)), 1.0),     # slope 3/2
    (2, 1, lambda E: E, 1.0),                                         # slope 1
]


@pytest.mark.parametrize("span, inference, cut, top", AXIS_CUTS, ids=MODE_IDS)
def test_cut_through_the_origin_in_closed_form(span, inference, cut, top):
    system = pi_system(span, inference)
    for E in np.linspace(0.0, top, 41):
        assert system(E, 0.0) == pytest.approx(cut(E), abs=1e-14), E
        assert system(0.0, E) == pytest.approx(cut(E), abs=1e-14), E   # the table is symmetric
        assert system(-E, 0.0) == pytest.approx(-cut(E), abs=1e-14), E


def test_span_1_keeps_zero_gain_at_the_origin():
    for E in (1e-3, 1e-2, 0.1):
        assert PI_SYSTEM(E, 0.0) == pytest.approx(E**2 / 2, rel=E)


def test_span_2_min_max_slope_at_the_origin():
    """Exactly 3/2 (f(E, 0) = (3E - E^2) / (2 (1 + E - E^2)) = 3E/2 - 2E^2 + ...).

    The secant over 0.01, the central difference (f(h) - f(-h)) / 2h at h = 0.01,
    is the "about 1.48" of DESIGN section 6.
    """
    system = pi_system(2, 0)
    for h in (1e-5, 1e-6):
        assert (system(h, 0.0) - system(-h, 0.0)) / (2 * h) == pytest.approx(1.5, abs=3 * h)
        assert (system(0.0, h) - system(0.0, -h)) / (2 * h) == pytest.approx(1.5, abs=3 * h)
    h = 0.01
    assert (system(h, 0.0) - system(-h, 0.0)) / (2 * h) == pytest.approx(1.48, abs=0.01)
    assert system(1.0, 0.0) == 1.0


def test_fuzzy_pi_block_uses_the_chosen_mode():
    pi = FuzzyPI.from_parameters({"GE": 2.0, "GCE": 1.0, "GU": 0.1, "sample_time": 0.0,
                                  "u_start": 0.3, "output_span": 2, "inference": 1})
    assert pi.system is pi_system(2, 1)
    # sample 0: e = .25, de = 0 -> E = .5, DE = 0 -> dU = E (the linear PI on the axis)
    assert pi.evaluate([1.0, 0.75])[0] == pytest.approx(0.3 + 0.1 * 0.5, abs=1e-15)
    pi.do_step(0.0, 1.0, [1.0, 0.75])
    # sample 1: e = -.25, de = -.5 -> E = -.5, DE = -.5
    expected = 0.35 + 0.1 * pi_system(2, 1)(-0.5, -0.5)
    assert pi.evaluate([1.0, 1.25])[0] == pytest.approx(expected, abs=1e-15)
    assert FuzzyPI(1.0, 1.0, 1.0).system is PI_SYSTEM


@pytest.mark.parametrize("values, error, message", [
    ({"output_span": 3}, ValueError, "output_span must be in \\[1, 2\\]"),
    ({"output_span": 0}, ValueError, "output_span must be in \\[1, 2\\]"),
    ({"inference": 2}, ValueError, "inference must be in \\[0, 1\\]"),
    ({"inference": 0.5}, TypeError, "inference is an Integer"),
])
def test_fuzzy_pi_refuses_bad_modes(values, error, message):
    with pytest.raises(error, match=message):
        FuzzyPI.from_parameters(values)


@pytest.mark.parametrize("name", ["output_span", "inference"])
def test_fuzzy_pi_mode_is_fixed_after_initialisation(name):
    with pytest.raises(ValueError, match="fixed after initialisation"):
        FuzzyPI.from_parameters().tune({name: 1})


def test_surface_figures_are_written_for_every_mode(tmp_path):
    from scenarios.paper import fuzzy_surfaces
    assert fuzzy_surfaces.main(["--out", str(tmp_path), "--points", "11"]) == 0
    folder = tmp_path / "fuzzy_surfaces"
    names = sorted(p.name for p in folder.iterdir())
    assert names == ["span1_min-max.png", "span1_product-sum.png", "span2_min-max.png",
                     "span2_product-sum.png"]     # and no temporary file left behind
    assert all((folder / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names)
