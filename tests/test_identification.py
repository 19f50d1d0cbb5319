"""Identification from a step test (components/identification.py, components/step_test.py):
the analytic step responses against the exact LTI ones, the paper's nominal plant found
again from noisy step data, and bad data refused with its reason."""

from __future__ import annotations

import numpy as np
import pytest

from components.identification import fit_element, step_model
from components.plant_file import load_plant
from components.runtime.mpc_design import step_response
from components.runtime.plant import NOMINAL, REAL, ElementParameters
from components.step_test import StepTestError, identify, read_step_test, write_step_test
from native_helpers import FOREIGN_NAMES

H = 0.1
#: the step test: u1 steps at 10 s, u2 at 210 s (each by 1), 410 s in all
STEPS = {1: 10.0, 2: 210.0}
STOP = 410.0
NOISE = 1e-3
#: the structure each of the paper's nominal elements has
TRUE_STRUCTURE = {"g11": "SOPDT+zero", "g12": "SOPDT+zero", "g21": "SOPDT", "g22": "SOPDT+zero"}


@pytest.mark.parametrize("p", [*NOMINAL.values(), *REAL.values(),
                               ElementParameters(2.0, 0.0, 5.0, 0.0, 1.0),      # FOPDT
                               ElementParameters(-1.0, 0.0, 4.0, 4.0, 0.5),     # repeated lag
                               ElementParameters(1.5, 3.0, 0.0, 2.0, 0.3)])     # one lag, a zero
def test_the_analytic_step_response_is_the_exact_one(p):
    t = np.arange(1500) * H
    exact = step_response(p, H, len(t) - 1)
    assert np.max(np.abs(step_model(p, t) - exact)) <= 1e-11 * abs(p.K)


def simulated(noise=NOISE, seed=1, steps=STEPS, stop=STOP, amplitude=(1.0, 1.0)):
    """The step test of the paper's nominal plant, with measurement noise of std ``noise``."""
    t = np.arange(round(stop / H) + 1) * H
    rng = np.random.default_rng(seed)
    data = {"time": t}
    for j in (1, 2):
        data[f"u{j}"] = np.where(t >= steps[j] - 1e-9, amplitude[j - 1], 0.0)
    for i in (1, 2):
        y = np.zeros_like(t)
        for j in (1, 2):
            k = int(round(steps[j] / H))
            y[k:] += amplitude[j - 1] * step_response(NOMINAL[f"g{i}{j}"], H, len(t) - 1 - k)
        data[f"y{i}"] = y + rng.normal(scale=noise, size=len(t))
    return data


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    path = write_step_test(tmp_path_factory.mktemp("step_test") / "grinding.csv", simulated())
    return identify(read_step_test(path))


@pytest.mark.parametrize("element", NOMINAL)
def test_the_papers_nominal_plant_is_found_again_from_noisy_step_data(identified, element):
    fit, truth = identified[element], NOMINAL[element]
    p = fit.parameters
    assert fit.structure == TRUE_STRUCTURE[element]
    assert abs(p.K - truth.K) <= 0.05 * abs(truth.K)
    for found, true in zip(sorted((p.T1, p.T2)), sorted((truth.T1, truth.T2))):
        assert abs(found - true) <= 0.05 * true, (element, p)
    assert abs(p.zero - truth.zero) <= 0.05 * abs(truth.zero) or truth.zero == p.zero == 0.0
    assert abs(p.delay - truth.delay) <= 0.2


@pytest.mark.parametrize("element", NOMINAL)
def test_the_fitted_step_response_is_within_one_percent_of_the_final_value(identified, element):
    t = np.arange(2000) * H
    truth = step_response(NOMINAL[element], H, len(t) - 1)
    error = np.max(np.abs(step_model(identified[element].parameters, t) - truth))
    assert error <= 0.01 * abs(NOMINAL[element].K), (element, error)


def test_a_noiseless_fopdt_is_chosen_as_fopdt():
    t = np.arange(1000) * H
    p = ElementParameters(3.0, 0.0, 7.0, 0.0, 2.3)
    chosen, fits = fit_element(t, step_model(p, t))
    assert chosen.structure == "FOPDT" and set(fits) == {"FOPDT", "SOPDT", "SOPDT+zero"}
    assert chosen.parameters.delay == pytest.approx(2.3, abs=1e-3)


def test_the_design_command_writes_the_identified_plant_file(tmp_path, capsys):
    from components.design import main
    csv = write_step_test(tmp_path / "my_mill.csv", simulated(noise=0.0))
    out = tmp_path / "my_mill.toml"
    assert main(["--from-step-test", str(csv), "--write", str(out), "--outer", "fuzzy"]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out}" in text and "g21: SOPDT " in text
    plant = load_plant(out)
    assert plant.name == "my_mill"
    for element, truth in NOMINAL.items():
        assert plant.nominal[element].parameters.K == pytest.approx(truth.K, rel=1e-3)


def _edited(edit):
    data = simulated()
    edit(data)
    return data


BAD = [
    ("no step", lambda d: d.update(u2=np.zeros_like(d["u2"])), "u2 never steps"),
    ("both at once", lambda d: d.update(u2=d["u1"].copy()), "u1 and u2 step at the same time"),
    ("a second step", lambda d: d["u1"].__setitem__(slice(3000, None), 2.0), "u1 changes 2 times"),
    ("too short", lambda d: [d.__setitem__(c, d[c][:2400]) for c in list(d)],
     "too short a record after the u2 step"),
    ("too few samples", lambda d: [d.__setitem__(c, d[c][:2110]) for c in list(d)],
     "too short a record after the u2 step: 10 samples"),
]


@pytest.mark.parametrize("what, edit, reason", BAD, ids=[b[0] for b in BAD])
def test_step_data_that_cannot_be_identified_is_refused_with_its_reason(what, edit, reason):
    with pytest.raises(StepTestError, match=reason.replace("(", r"\(")):
        identify(_edited(edit))


@pytest.mark.parametrize("what, text, reason", [
    ("non-finite", "time,u1,u2,y1,y2\n0,0,0,0,0\n0.1,1,0,nan,0\n", "line 3: y1 = nan is not finite"),
    ("missing column", "time,u1,u2,y1\n0,0,0,0\n", "no column 'y2'"),
    ("not a number", "time,u1,u2,y1,y2\n0,0,0,x,0\n", "line 2: not a number"),
    ("short row", "time,u1,u2,y1,y2\n0,0,0,0\n", "line 2: 4 fields"),
    ("time backwards", "time,u1,u2,y1,y2\n0,0,0,0,0\n0.2,0,0,0,0\n0.1,0,0,0,0\n",
     "line 4: time must increase"),
])
def test_a_bad_step_test_file_is_refused_naming_the_line(tmp_path, what, text, reason):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(StepTestError, match=reason) as info:
        read_step_test(path)
    assert str(path) in str(info.value)


@pytest.fixture(scope="module")
def from_fmu(native_dir):
    from components.step_test import run_on_fmu
    return identify(run_on_fmu(native_dir / "GrindingCircuit.fmu"))


@pytest.mark.parametrize("element", REAL)
def test_the_step_test_on_the_plant_fmu_finds_its_parameters(from_fmu, element):
    """The native GrindingCircuit FMU at its defaults is the paper's perturbed plant (REAL):
    noiseless, the fit finds it to round-off (lags in order: T1 >= T2)."""
    truth, p = REAL[element], from_fmu[element].parameters
    assert from_fmu[element].structure == ("SOPDT" if truth.zero == 0.0 else "SOPDT+zero")
    assert (p.K, p.zero, p.delay) == pytest.approx((truth.K, truth.zero, truth.delay), rel=1e-6)
    assert (p.T1, p.T2) == pytest.approx(tuple(sorted((truth.T1, truth.T2), reverse=True)),
                                         rel=1e-6)


def test_the_design_command_runs_the_step_test_on_a_plant_fmu(native_dir, tmp_path, capsys):
    from components.design import main
    out = tmp_path / "mill.toml"
    assert main(["--from-fmu", str(native_dir / "GrindingCircuit.fmu"), "--horizon", "150",
                 "--step-sizes", "0.5", "-2", "--write", str(out), "--outer", "fuzzy"]) == 0
    data = read_step_test(out.with_suffix(".csv"))          # the record is kept
    assert data["time"][-1] == pytest.approx(310.0) and set(data["u2"]) == {0.0, -2.0}
    assert load_plant(out).nominal["g21"].parameters.K == pytest.approx(REAL["g21"].K, rel=1e-6)
    assert "g21: SOPDT " in capsys.readouterr().out


@pytest.mark.parametrize("names, reason", [
    (("u1", "y1", "y1", "y2"), "no Real input 'y1' for u2"),
    (("u1", "u2", "y1", "nothing"), "no Real output 'nothing' for y2"),
])
def test_a_step_test_on_an_fmu_refuses_names_it_does_not_have(native_dir, names, reason):
    from components.step_test import run_on_fmu
    with pytest.raises(StepTestError, match=reason) as info:
        run_on_fmu(native_dir / "GrindingCircuit.fmu", names=names)
    assert "its Real inputs:" in str(info.value) or "its Real outputs:" in str(info.value)


def test_an_uncoupled_element_and_an_awkward_path_still_give_a_loadable_plant_file(tmp_path, capsys):
    """g12 = 0 (no response to u2 on y1: the fit's final value is 0) and a source path
    with a backslash and a quote: the written file reads back with its source intact."""
    from components.design import main
    data = simulated(noise=0.0)
    k = int(round(STEPS[2] / H))
    data["y1"][k:] = data["y1"][k:] - step_response(NOMINAL["g12"], H, len(data["y1"]) - 1 - k)
    csv = write_step_test(tmp_path / 'odd\\"name.csv', data)
    out = tmp_path / "odd.toml"
    assert main(["--from-step-test", str(csv), "--write", str(out), "--outer", "fuzzy"]) == 0
    plant = load_plant(out)
    assert plant.source == str(csv) and abs(plant.nominal["g12"].parameters.K) < 1e-9
    assert "g12:" in capsys.readouterr().out


@pytest.mark.parametrize("argv, reason", [
    (["--horizon", "10"], "--horizon belongs to --from-fmu"),
    (["--step-sizes", "1", "2"], "--step-sizes belongs to --from-fmu"),
    (["--write", "x.toml"], "--write belongs to"),
    (["plants/wood_berry.toml", "--from-step-test", "x.csv"], "give one of"),
])
def test_options_that_would_be_ignored_are_refused(argv, reason, capsys):
    from components.design import main
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2 and reason in capsys.readouterr().err


@pytest.mark.parametrize("options, reason", [
    ({"horizon": -1.0}, "horizon must be finite and > 0"),
    ({"horizon": float("nan")}, "horizon must be finite and > 0"),
    ({"sizes": (1.0, 0.0)}, "step sizes must be finite and nonzero"),
])
def test_a_step_test_on_an_fmu_refuses_bad_settings(native_dir, options, reason):
    from components.step_test import run_on_fmu
    with pytest.raises(StepTestError, match=reason):
        run_on_fmu(native_dir / "GrindingCircuit.fmu", **options)


def test_a_zero_without_a_lag_has_no_step_model():
    with pytest.raises(ValueError, match="improper"):
        step_model(ElementParameters(1.0, 2.0, 0.0, 0.0, 1.0), np.arange(5.0))


def test_the_foreign_plant_fmu_answers_the_step_test_as_our_grinding_circuit(
        foreign_fmu, native_dir):
    from components.step_test import run_on_fmu
    ours = run_on_fmu(native_dir / "GrindingCircuit.fmu")
    theirs = run_on_fmu(foreign_fmu, names=FOREIGN_NAMES)
    for column in ("time", "u1", "u2"):
        assert np.array_equal(ours[column], theirs[column])
    for column in ("y1", "y2"):
        np.testing.assert_allclose(theirs[column], ours[column], rtol=0, atol=1e-12)


def test_the_design_command_identifies_the_foreign_plant_fmu(foreign_fmu, tmp_path, capsys):
    from components.design import main
    out = tmp_path / "foreign.toml"
    assert main(["--from-fmu", str(foreign_fmu), "--fmu-names", *FOREIGN_NAMES,
                 "--write", str(out), "--outer", "fuzzy"]) == 0
    plant = load_plant(out)
    for element, truth in REAL.items():
        p = plant.nominal[element].parameters
        assert (p.K, p.zero, p.delay) == pytest.approx((truth.K, truth.zero, truth.delay),
                                                       rel=1e-6), element
    assert "identified from" in capsys.readouterr().out
