"""The gain-tuning procedure (scenarios.studies.tune_gains) and the span-2 gains it gave."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.analysis.sampled_loop import spectral_radius
from components.runtime.errors import SimulationError
from components.runtime.fuzzy_pi import DEFAULT_GAINS, SPAN2_GAINS
from scenarios.paper import setpoint_tracking, step_output_disturbance
from scenarios.studies import tune_gains
from components.gains import loop_directions, round_gains, round_significant
from components.runtime.plant import NOMINAL
from scenarios.studies.tune_gains import (FAILED_RUN_COST, UNSTABLE_PENALTY, experiments,
                                          objective, run_cost)

SHORT = 300.0   # s: a short horizon keeps the penalty tests fast
MEDIUM = 600.0  # s: the shortest scaled horizon in which every tuned run settles


def test_objective_is_finite_and_lower_at_the_span2_gains():
    tuned = objective(SPAN2_GAINS, output_span=2, stop_time=MEDIUM)
    default = objective(DEFAULT_GAINS, output_span=2, stop_time=MEDIUM)
    assert math.isfinite(tuned) and math.isfinite(default)
    assert tuned < UNSTABLE_PENALTY         # no run of the tuned gains is penalised
    assert default > UNSTABLE_PENALTY       # the default gains are unstable with span 2
    assert tuned < default


@pytest.mark.slow
def test_full_length_objective_at_the_span2_gains_is_the_tuned_value():
    # the value `python -m scenarios.studies.tune_gains --output-span 2` printed for the rounded gains
    assert objective(SPAN2_GAINS, output_span=2) == pytest.approx(95.81, abs=0.01)


def test_span2_gains_stabilise_the_linearised_loop_where_the_defaults_do_not():
    assert spectral_radius((20.0, 20.0), output_span=2, gains=SPAN2_GAINS) < 1.0
    assert spectral_radius((20.0, 20.0), output_span=2, gains=DEFAULT_GAINS) > 1.0


def test_span2_gains_are_rounded_and_signed_by_the_loop_direction():
    assert round_gains(SPAN2_GAINS) == SPAN2_GAINS
    directions = loop_directions(NOMINAL)
    assert directions == {1: -1.0, 2: 1.0}
    for loop, (GE, GCE, GU) in SPAN2_GAINS.items():
        assert GE > 0 and GCE > 0 and math.copysign(1.0, GU) == directions[loop]


def test_an_unstable_gain_set_takes_the_finite_penalty():
    run = experiments(SHORT)[0]
    cost = run_cost(DEFAULT_GAINS, run, output_span=2)
    assert math.isfinite(cost) and UNSTABLE_PENALTY < cost <= 2 * UNSTABLE_PENALTY


def test_a_failed_or_non_finite_run_costs_the_failure_penalty(monkeypatch):
    run = experiments(SHORT)[0]

    def failing(*args, **kwargs):
        raise SimulationError("made to fail", None)

    monkeypatch.setattr(tune_gains, "simulate", failing)
    assert run_cost(SPAN2_GAINS, run, output_span=2) == FAILED_RUN_COST

    def not_finite(parameters, step, stop, start, record):
        data = np.zeros(3, dtype=[("time", float)] + [(name, float) for name in record])
        data["time"] = [0.0, 0.1, 0.2]
        data["plant.y1"][1] = math.nan
        return data

    monkeypatch.setattr(tune_gains, "simulate", not_finite)
    assert run_cost(SPAN2_GAINS, run, output_span=2) == FAILED_RUN_COST
    bad = {1: (math.inf, 10.0, -0.01), 2: SPAN2_GAINS[2]}
    assert objective(bad, output_span=2, stop_time=SHORT) == 4 * FAILED_RUN_COST


def test_experiments_at_full_length_are_the_scenarios_steps():
    runs = experiments()
    assert [r.name for r in runs] == ["fuzzy_setpoint", "fuzzy_output_disturbance",
                                      "idob_fuzzy_setpoint", "idob_fuzzy_output_disturbance"]
    assert [r.idob_enabled for r in runs] == [False, False, True, True]
    assert all(r.stop_time == 1500.0 for r in runs)
    for run in runs:
        scenario = (setpoint_tracking if "setpoint" in run.name else step_output_disturbance).EXCITATION
        assert run.excitation == scenario
    assert experiments(300.0)[1].excitation["d_out2_step_time"] == pytest.approx(120.0)


@pytest.mark.parametrize("stop_time", [0.0, -1.0, math.nan, math.inf])
def test_experiments_refuse_a_bad_horizon(stop_time):
    with pytest.raises(ValueError, match="stop_time"):
        experiments(stop_time)


@pytest.mark.parametrize("value, expected", [
    (5.53, 5.5), (5.55, 5.6), (-0.02849, -0.028), (-0.0285, -0.029), (16.4, 16.0),
    (0.009049, 0.009), (0.00949, 0.0095), (9.96, 10.0), (-9.96, -10.0), (125.0, 130.0),
    (0.125, 0.13), (1234.0, 1200.0), (3.0, 3.0), (0.0, 0.0), (7, 7.0),
])
def test_round_significant_two_digits(value, expected):
    assert round_significant(value) == expected


def test_round_significant_other_digits():
    assert round_significant(0.012345, 3) == 0.0123
    assert round_significant(987.0, 1) == 1000.0


@pytest.mark.parametrize("value, digits, error, message", [
    (math.nan, 2, ValueError, "non-finite"), (math.inf, 2, ValueError, "non-finite"),
    (1.0, 0, ValueError, "at least 1"), ("1.0", 2, TypeError, "real number"),
    (True, 2, TypeError, "real number"), (1.0, 2.0, TypeError, "digits"),
])
def test_round_significant_refuses(value, digits, error, message):
    with pytest.raises(error, match=message):
        round_significant(value, digits)


@pytest.mark.parametrize("gains, error", [
    ({1: (1.0, 1.0, -1.0)}, TypeError), ([(1.0, 1.0, 1.0)] * 2, TypeError),
    ({1: (1.0, 1.0), 2: (1.0, 1.0, 1.0)}, ValueError),
])
def test_objective_refuses_malformed_gains(gains, error):
    with pytest.raises(error, match="gains"):
        objective(gains, output_span=2, stop_time=SHORT)


# -- another plant (issue 16: tune_gains --plant) ----------------------------------------
@pytest.fixture(scope="module")
def wood_berry():
    from components.plant_file import PLANTS, load_plant
    return load_plant(PLANTS / "wood_berry.toml").paper_parameters("nominal")


def test_the_loop_directions_are_the_signs_of_the_plants_diagonal_gains(wood_berry):
    assert loop_directions(wood_berry) == {1: 1.0, 2: -1.0}     # 12.8 and -19.4


def test_the_paper_plants_file_gives_the_default_objective():
    from components.plant_file import DEFAULT_PLANT, load_plant
    nominal = load_plant(DEFAULT_PLANT).paper_parameters("nominal")
    run = experiments(SHORT)[3]                              # IDOB-FUZZY, output steps
    assert run_cost(SPAN2_GAINS, run, output_span=2, nominal=nominal) == \
        run_cost(SPAN2_GAINS, run, output_span=2)


def test_runs_on_another_plant_run_it_and_design_the_idobs_on_it(wood_berry, monkeypatch):
    seen = []
    real = tune_gains.simulate

    def spy(parameters, *args):
        seen.append(parameters)
        return real(parameters, *args)

    monkeypatch.setattr(tune_gains, "simulate", spy)
    gains = {1: (1.0, 1.0, 0.01), 2: (1.0, 1.0, -0.01)}
    run = experiments(SHORT)[2]                              # IDOB-FUZZY, set-point steps
    cost = run_cost(gains, run, nominal=wood_berry)
    assert math.isfinite(cost) and cost != run_cost(gains, run)
    plant, idob1 = seen[0]["plant"], seen[0]["idob1"]
    assert plant["g12_K"] == -18.9 and plant["g21_delay"] == 7.0
    assert (idob1["K"], idob1["T1"], idob1["delay"]) == (12.8, 16.7, 1.0)


def test_tune_on_another_plant_signs_gu_by_its_directions(wood_berry):
    result = tune_gains.tune(stop_time=100.0, max_evaluations=2, nominal=wood_berry, log=None)
    assert result["directions"] == {1: 1.0, 2: -1.0}
    for key in ("optimum", "gains"):
        assert result[key][1][2] > 0 > result[key][2][2]
    # what `design --configure --gains` checks the file against
    assert (result["output_span"], result["inference"], result["alpha"]) == (1, 0, 10.0)
    assert result["nominal"]["g11"] == [12.8, 0.0, 16.7, 0.0, 1.0]


def test_the_command_tunes_on_a_plant_in_coefficient_form_and_the_design_takes_its_gains(
        tmp_path, fmu_dir):
    import json

    from components import design
    from components.configure import read_gains
    from components.plant_file import PLANTS, load_plant
    path, output = PLANTS / "complex_rhp_third_order.toml", tmp_path / "gains.json"
    assert tune_gains.main(["--plant", str(path), "--output", str(output), "--stop-time",
                            "100", "--max-evaluations", "2"]) == 0
    data = json.loads(output.read_text())
    assert data["nominal"]["g11"] == {"num": [40.0, -8.0, 2.0],
                                      "den": [100.0, 80.0, 17.0, 1.0], "delay": 3.0}
    assert data["nominal"]["g12"] == [0.3, 0.0, 8.0, 0.0, 2.0]      # each in its own form
    assert data["directions"] == {"1": 1.0, "2": 1.0}             # g11(0) = 2, g22(0) = 1.5
    assert read_gains(output, load_plant(path)) == {int(k): tuple(v)
                                                    for k, v in data["gains"].items()}
    folder = tmp_path / "configured"
    assert design.main([str(path), "--outer", "fuzzy", "--configure", str(folder), "--gains",
                        str(output), "--fmus", str(fmu_dir)]) == 0
    assert (folder / "complex_rhp_third_order_idob_fuzzy_parameters.csv").is_file()
