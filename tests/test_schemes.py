"""The schemes of the paper scenarios: case keys, topologies, parameters, and the MPC's alpha."""

from __future__ import annotations

import importlib
import math

import pytest

from components.system import FUZZY_LOOP, MPC_LOOP
from scenarios import schemes
from scenarios.run_all import SCENARIOS

SCHEMES = schemes.SCHEMES


@pytest.mark.parametrize("key, scheme", [
    ("fuzzy", "fuzzy"), ("idob_fuzzy_alpha15", "fuzzy"), ("real_idob_fuzzy", "fuzzy"),
    ("nominal_fuzzy", "fuzzy"), ("mpc", "mpc"), ("idob_mpc_alpha40", "mpc"),
    ("nominal_idob_mpc", "mpc"), ("sample_3_idob_mpc", "mpc"), ("fuzzy_span2", "fuzzy_span2"),
    ("idob_fuzzy_span2_alpha20", "fuzzy_span2"),
])
def test_every_case_key_names_its_scheme(key, scheme):
    assert schemes.scheme_of(key) == scheme


def test_a_key_without_a_scheme_is_refused_by_name():
    with pytest.raises(ValueError, match="'alpha_15' names no scheme"):
        schemes.scheme_of("alpha_15")


def test_idob_keys_keep_the_schemes_apart():
    keys = ["idob_fuzzy_alpha15", "idob_fuzzy_alpha40", "fuzzy", "idob_fuzzy_span2_alpha20",
            "fuzzy_span2", "idob_mpc_alpha15", "idob_mpc_alpha4", "mpc", "idob_mpc_alpha12.5"]
    assert SCHEMES["fuzzy"].idob_keys(keys) == ["idob_fuzzy_alpha15", "idob_fuzzy_alpha40"]
    assert SCHEMES["mpc"].idob_keys(keys) == ["idob_mpc_alpha15", "idob_mpc_alpha4",
                                              "idob_mpc_alpha12.5"]
    assert SCHEMES["fuzzy_span2"].idob_keys(keys) == ["idob_fuzzy_span2_alpha20"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_paper_scenario_runs_both_outer_loops_and_the_span2_variant(name):
    cases = {c.key: c for c in importlib.import_module(f"scenarios.paper.{name}").build().cases}
    alpha = schemes.MPC_RECOMMENDED_ALPHA
    for key in ("mpc", "idob_mpc_alpha15", "idob_mpc_alpha40", f"idob_mpc_alpha{alpha:g}",
                "fuzzy_span2", "idob_fuzzy_span2_alpha20"):
        assert key in cases, sorted(cases)
    for key, case in cases.items():
        scheme = schemes.scheme_of(key)
        topology = MPC_LOOP if scheme == "mpc" else FUZZY_LOOP
        assert case.topology is topology and set(case.parameters) == set(topology.instances)
        assert case.parameters["idob1"]["enabled"] is case.idob
        if key.startswith("idob_"):
            a = float(key.rsplit("alpha", 1)[1])
            assert case.parameters["idob1"]["alpha"] == case.parameters["idob2"]["alpha"] == a
        if scheme == "fuzzy_span2":
            from components.runtime.fuzzy_pi import SPAN2_GAINS
            for i in (1, 2):
                fuzzy = case.parameters[f"fuzzy{i}"]
                assert fuzzy["output_span"] == 2
                assert (fuzzy["GE"], fuzzy["GCE"], fuzzy["GU"]) == SPAN2_GAINS[i]
        elif scheme == "fuzzy":
            assert "output_span" not in case.parameters["fuzzy1"]


@pytest.mark.slow
def test_the_mpc_loops_alpha_is_the_analysis_recommendation_rounded_up(recommendation):
    """The table is ``recommend_alpha(outer="mpc", equal=True)`` (a session fixture:
    tests/test_analysis.py checks its bounds)."""
    alphas = {r.alpha for r in recommendation("mpc", True)}
    assert len(alphas) == 1                       # one alpha for both loops
    (recommended,) = alphas
    digits = 10 ** (math.floor(math.log10(recommended)) - 1)
    assert schemes.MPC_RECOMMENDED_ALPHA == math.ceil(recommended / digits) * digits
    assert schemes.MPC_RECOMMENDED_ALPHA in SCHEMES["mpc"].alphas
