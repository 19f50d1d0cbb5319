"""Mamdani engine and fuzzy PI against hand-computed centroids and scikit-fuzzy (DESIGN section 6)."""

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from components.runtime.fuzzy_engine import MamdaniSystem, Triangle, clipped_centroid
from components.runtime.fuzzy_rules import (FIG5_TERMS, PI_RULES, PI_SYSTEM, PI_TERMS, TABLE_II,
                                           table_ii_system)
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
