"""The four FMUs: modelDescription, equivalence with the core, state, errors, other engines."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest
from fmpy.fmi2 import fmi2Error
from fmpy.validation import validate_fmu

from components.runtime import fuzzy_pi, idob, plant, signals
from components.runtime.plant import REAL
from components.system import COMPONENTS
from conftest import sopdt_step
from fmi_helpers import Opened, check_state_round_trip, status_of

MODELS = ["GrindingCircuit", "Idob", "FuzzyPrefilter", "Excitation"]
CORE = {"GrindingCircuit": plant.GrindingCircuit, "Idob": idob.Idob,
        "FuzzyPrefilter": fuzzy_pi.FuzzyPI, "Excitation": signals.Excitation}

# DESIGN sections 4-7: inputs, outputs -> same-instant dependencies
DESIGN_PORTS = {
    "GrindingCircuit": (["u1", "u2", "d_in1", "d_in2", "d_out1", "d_out2", "n1", "n2"],
                        {"y1": {"d_out1"}, "y2": {"d_out2"}, "y1_meas": {"d_out1", "n1"},
                         "y2_meas": {"d_out2", "n2"}}),
    "Idob": (["u0", "y"], {"u": {"u0", "y"}, "d_hat": {"u0", "y"}}),
    "FuzzyPrefilter": (["r", "y"], {"u0": {"r", "y"}}),
    "Excitation": ([], {c: set() for c in ("r1", "r2", "d_in1", "d_in2", "d_out1", "d_out2",
                                           "n1", "n2")}),
}
DESIGN_PARAMETERS = {
    "GrindingCircuit": {f"{g}_{f}" for g in ("g11", "g12", "g21", "g22")
                        for f in ("K", "zero", "T1", "T2", "delay",
                                  *(f"{part}[{i}]" for part in ("num", "den")
                                    for i in range(1, 10)))},      # DESIGN 13
    "Idob": {"K", "zero", "T1", "T2", "delay", "alpha", "order", "sample_time", "enabled",
             "u_min", "u_max", *(f"nominal_{part}[{i}]" for part in ("num", "den")
                                 for i in range(1, 10))},       # DESIGN 13's structured names
    "FuzzyPrefilter": {"GE", "GCE", "GU", "sample_time", "u_min", "u_max", "u_start",
                       "output_span", "inference"},
}


@pytest.mark.parametrize("name", MODELS)
def test_built_and_valid(fmu_dir, name):
    fmu = fmu_dir / f"{name}.fmu"
    assert fmu.is_file()
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as zf:
        names = zf.namelist()
    assert "documentation/index.html" in names
    assert f"binaries/linux64/{name}.so" in names


@pytest.mark.parametrize("name", MODELS)
def test_model_description_is_the_design(extracted, name):
    from fmpy import read_model_description
    md = read_model_description(str(extracted[name][0]))
    variables = {v.name: v for v in md.modelVariables}
    inputs, outputs = DESIGN_PORTS[name]
    assert [v.name for v in md.modelVariables if v.causality == "input"] == inputs
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps == outputs
    assert {u.variable.name for u in md.initialUnknowns} == set(outputs)
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    if name in DESIGN_PARAMETERS:
        assert parameters == DESIGN_PARAMETERS[name]
    assert all(v.description for v in md.modelVariables)
    defaults = COMPONENTS[name].defaults()
    for p in parameters:
        start = variables[p].start
        expected = defaults[p]
        assert (start.lower() == str(expected).lower()) if isinstance(expected, bool) \
            else float(start) == float(expected), p
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.needsExecutionTool
    if name == "Idob":
        assert variables["order"].type == "Integer"
        assert variables["enabled"].type == "Boolean"
    if name == "FuzzyPrefilter":
        for p, bounds in (("output_span", ("1", "2")), ("inference", ("0", "1"))):
            assert variables[p].type == "Integer" and variables[p].variability == "fixed"
            assert (str(variables[p].min), str(variables[p].max)) == bounds, p


def run_fmu(o: Opened, H, inputs_of_k, steps, parameters=None, start_time=0.0):
    """Outputs (interface order) at every communication point before each step."""
    o.start(start_time, parameters)
    itf = COMPONENTS[o.model_description.coSimulation.modelIdentifier]
    rows = []
    for k in range(steps):
        t = start_time + k * H
        o.set(**dict(zip(itf.input_names, inputs_of_k(k))))
        rows.append(o.get(*itf.output_names))
        o.fmu.doStep(t, H)
    return np.array(rows)


def run_core(name, H, inputs_of_k, steps, parameters=None, start_time=0.0):
    block = CORE[name].from_parameters(parameters, start_time)
    rows = []
    for k in range(steps):
        t = start_time + k * H
        inputs = list(inputs_of_k(k))
        rows.append(block.evaluate(inputs))
        block.do_step(t, H, inputs)
    return np.array(rows)


@pytest.mark.parametrize("H", [0.1, 0.37])
def test_plant_fmu_step_response_is_analytic(open_fmu, H):
    steps = int(round(100 / H))
    rows = run_fmu(open_fmu("GrindingCircuit"), H, lambda k: [1.0] + [0.0] * 7, steps)
    t = np.arange(steps) * H
    assert np.max(np.abs(rows[:, 0] - sopdt_step(REAL["g11"], t))) < 1e-12
    assert np.max(np.abs(rows[:, 1] - sopdt_step(REAL["g21"], t))) < 1e-12


def random_inputs(name, seed, steps):
    rng = np.random.default_rng(seed)
    n = len(COMPONENTS[name].inputs)
    table = rng.normal(scale=0.2, size=(steps, n))
    hold = rng.integers(1, 6, size=steps)  # hold values for a few steps now and then
    for k in range(1, steps):
        if hold[k] > 3:
            table[k] = table[k - 1]
    return lambda k: table[k]


CORE_CASES = [
    ("GrindingCircuit", 0.37, {}),
    ("GrindingCircuit", 0.3, {"g11_delay": 0.9, "start": 5.0}),       # delay = 3 H, t0 = 5
    ("Idob", 0.3, {"sample_time": 1.0, "start": 5.0}),                  # samples 5, 6.2, 7.1 ...
    ("Idob", 0.1, {}),
    ("Idob", 0.37, {"sample_time": 1.0, "alpha": 2.0, "order": 2}),
    ("Idob", 0.3, {"sample_time": 0.0, "u_min": -0.1, "u_max": 0.1, "K": 0.91,
                   "zero": -4.8, "T1": 3.6, "T2": 2.2, "delay": 0.8}),
    ("FuzzyPrefilter", 0.1, {}),
    ("FuzzyPrefilter", 0.7, {"sample_time": 2.0, "GE": 3.0, "GCE": 5.0, "GU": 0.2,
                             "u_start": 0.1}),
    ("FuzzyPrefilter", 0.7, {"sample_time": 2.0, "GE": 3.0, "GCE": 5.0, "GU": 0.2,
                             "output_span": 2, "inference": 1}),
    ("FuzzyPrefilter", 0.3, {"GE": 3.0, "GCE": 5.0, "output_span": 2}),
    ("FuzzyPrefilter", 0.3, {"GE": 3.0, "GCE": 5.0, "inference": 1}),
    ("Excitation", 0.37, {"r1_step_amplitude": 0.5, "r1_step_time": 3.0,
                          "d_in2_sine_amplitude": 0.1, "d_in2_sine_frequency": 0.3,
                          "n1_noise_std": 0.01, "n2_noise_std": 0.02, "n2_noise_period": 0.5}),
]


@pytest.mark.parametrize("name, H, parameters", CORE_CASES)
def test_fmu_reproduces_its_core_block(open_fmu, name, H, parameters):
    steps = 300
    parameters = dict(parameters)
    start = parameters.pop("start", 0.0)
    inputs = random_inputs(name, 11, steps)
    from_fmu = run_fmu(open_fmu(name), H, inputs, steps, parameters, start)
    from_core = run_core(name, H, inputs, steps, parameters, start)
    assert np.max(np.abs(from_fmu - from_core)) <= 1e-12
    assert np.ptp(from_fmu) > 0.0  # something happened


@pytest.mark.parametrize("name", MODELS)
def test_state_get_set_serialize_and_reset(open_fmu, name):
    parameters = {"n1_noise_std": 0.01} if name == "Excitation" else {}
    check_state_round_trip(open_fmu, name, random_inputs(name, 5, 300), 0.37, parameters)


def test_two_idob_instances_stay_independent(open_fmu):
    params_a = {"alpha": 2.0}
    params_b = {"alpha": 9.0, "K": 0.91, "zero": -4.8, "T1": 3.6, "T2": 2.2, "delay": 0.8,
                "sample_time": 0.5}
    a, b = open_fmu("Idob", "a"), open_fmu("Idob", "b")
    a.start(0.0, params_a)
    b.start(0.0, params_b)
    inputs = random_inputs("Idob", 3, 200)
    rows_a, rows_b = [], []
    for k in range(200):
        for o, rows in ((a, rows_a), (b, rows_b)):
            o.set(u0=inputs(k)[0], y=inputs(k)[1])
            rows.append(o.get("u", "d_hat"))
            o.fmu.doStep(k * 0.1, 0.1)
    assert np.array_equal(rows_a, run_core("Idob", 0.1, inputs, 200, params_a))
    assert np.array_equal(rows_b, run_core("Idob", 0.1, inputs, 200, params_b))


LIBCOSIM_CASES = {
    "GrindingCircuit": {"u1": 1.0, "u2": -0.5, "d_out2": 0.05, "n1": 0.01},
    "Idob": {"u0": 0.3, "y": 0.1, "alpha": 3.0},
    "FuzzyPrefilter": {"r": 0.5, "y": 0.1},
    "Excitation": {"r1_step_amplitude": 0.5, "r1_step_time": 1.0, "d_in1_sine_amplitude": 0.1,
                   "d_in1_sine_frequency": 0.2, "n2_noise_std": 0.01},
}


@pytest.mark.parametrize("name", MODELS)
def test_libcosim_runs_each_fmu_like_fmpy(fmu_dir, open_fmu, name):
    pytest.importorskip("libcosimpy")
    values = LIBCOSIM_CASES[name]
    H, steps = 0.1, 50
    itf = COMPONENTS[name]
    from components.cosim.libcosim import run_fmu
    cosim = run_fmu(fmu_dir / f"{name}.fmu", values, itf.output_names, H, steps)
    o = open_fmu(name)
    parameters = {k: v for k, v in values.items() if k not in itf.input_names}
    o.start(0.0, parameters)
    o.set(**{k: v for k, v in values.items() if k in itf.input_names})
    rows = []
    for k in range(steps):
        o.fmu.doStep(k * H, H)
        rows.append(o.get(*itf.output_names))
    assert np.max(np.abs(cosim - np.array(rows))) <= 1e-12
    assert np.ptp(cosim) > 0.0


def test_bundle_runs_without_the_repository(fmu_dir, tmp_path):
    script = textwrap.dedent("""
        import sys
        sys.modules["components"] = None      # the repository's package cannot be imported
        import fmpy
        from pathlib import Path
        for name in ("GrindingCircuit", "Idob", "FuzzyPrefilter", "Excitation"):
            unzipdir = Path(fmpy.extract(sys.argv[1] + "/" + name + ".fmu", unzipdir=name)).resolve()
            result = fmpy.simulate_fmu(str(unzipdir), stop_time=5.0, output_interval=0.5)
            modules = [m for n, m in sys.modules.items() if n.startswith("idobfuzzy_")
                       and n.endswith("slaves." + {"GrindingCircuit": "grinding_circuit",
                                                "Idob": "idob",
                                                "FuzzyPrefilter": "fuzzy_prefilter",
                                                "Excitation": "excitation"}[name])]
            assert len(modules) == 1, modules
            loaded = Path(modules[0].__file__).resolve()
            assert loaded.is_relative_to(unzipdir.resolve() / "resources"), loaded
            print(name, len(result), loaded.relative_to(unzipdir.resolve()))
    """)
    result = subprocess.run([sys.executable, "-c", script, str(fmu_dir)], cwd=tmp_path,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert len(result.stdout.strip().splitlines()) == 4


# -- errors: an error status, a log line naming the cause, and the FMU lives on --------

def in_init(o: Opened):
    o.fmu.setupExperiment(startTime=0.0)
    o.fmu.enterInitializationMode()


def started(o: Opened):
    o.start(0.0)


ERROR_CASES = [
    # (FMU, how far to bring it, the failing call, text that must be logged)
    ("MpcPrefilter", in_init, lambda o: (o.set(Np=3, Nc=5), o.fmu.exitInitializationMode()),
     "Nc = 5 must be <= Np = 3"),
    ("MpcPrefilter", in_init, lambda o: (o.set(g11_T1=1e7), o.fmu.exitInitializationMode()),
     "g11: the model settles only after 3.10999e+08 s"),
    ("MpcPrefilter", in_init, lambda o: o.set(Nc=101), "parameter Nc must be in [1, 100]"),
    ("MpcPrefilter", started, lambda o: o.set(du_max=0.0), "du_max must be finite and > 0"),
    ("MpcPrefilter", started, lambda o: o.set(u_min=0.5, u_max=0.1), "u_min must be <= u_max"),
    ("MpcPrefilter", started, lambda o: o.set(Np=20), "parameter Np is fixed"),
    ("MpcPrefilter", started, lambda o: o.set(y2=math.inf), "input y2 must be finite"),
    ("MpcPrefilter", started, lambda o: (o.set(y1=1e308), o.fmu.doStep(0.0, 1.0)),
     "make moves whose free response overflows"),           # a state it could not restore
    ("Idob", started, lambda o: o.set(y=math.nan), "input y must be finite"),
    ("Idob", started, lambda o: o.set(u0=math.inf), "input u0 must be finite"),
    ("GrindingCircuit", started, lambda o: o.set(d_in2=math.nan), "input d_in2 must be finite"),
    ("FuzzyPrefilter", started, lambda o: o.set(r=-math.inf), "input r must be finite"),
    ("Idob", in_init, lambda o: (o.set(alpha=0.0), o.fmu.exitInitializationMode()),
     "alpha must be > 0"),
    ("Idob", in_init, lambda o: (o.set(K=0.0), o.fmu.exitInitializationMode()),
     "K must be nonzero"),
    ("Idob", in_init, lambda o: (o.set(zero=0.0, order=1), o.fmu.exitInitializationMode()),
     "order must be >= max(1, relative degree 2)"),
    ("Idob", in_init, lambda o: (o.set(T1=-1.0), o.fmu.exitInitializationMode()),
     "T1 must be >= 0"),
    ("Idob", in_init, lambda o: (o.set(delay=-2.0), o.fmu.exitInitializationMode()),
     "delay must be >= 0"),
    ("Idob", in_init, lambda o: (o.set(u_min=1.0, u_max=0.0), o.fmu.exitInitializationMode()),
     "u_min must be <= u_max"),
    ("Idob", in_init, lambda o: o.set(alpha=math.nan), "alpha must be finite"),
    # the coefficient form (DESIGN 13): contradictions name both parameters, models the root
    ("Idob", in_init, lambda o: (o.set(**{"nominal_den[9]": 1.0, "K": 2.0}),
                                 o.fmu.exitInitializationMode()),
     "K = 2.0 contradicts nominal_den[9] = 1.0"),
    ("Idob", in_init, lambda o: (o.set(**{"nominal_num[8]": 1.5}), o.fmu.exitInitializationMode()),
     "nominal_num[8] = 1.5 is set but every nominal_den[i] is 0"),
    ("Idob", in_init, lambda o: (o.set(**{"nominal_num[9]": 1.0, "nominal_den[8]": 1.0,
                                          "nominal_den[9]": -0.5}),
                                 o.fmu.exitInitializationMode()),
     "(nominal_num, nominal_den): unstable pole s = 0.5 (right half-plane)"),
    ("Idob", in_init, lambda o: (o.set(**{"nominal_num[7]": 1.0, "nominal_num[9]": 4.0,
                                          "nominal_den[6]": 1.0, "nominal_den[7]": 3.0,
                                          "nominal_den[8]": 3.0, "nominal_den[9]": 1.0}),
                                 o.fmu.exitInitializationMode()),
     "the zero s = 0 \u00b1 2j lies on the imaginary axis"),
    ("Idob", in_init, lambda o: (o.set(**{"nominal_num[8]": 1.0, "nominal_den[7]": 1.0,
                                          "nominal_den[8]": 2.0, "nominal_den[9]": 1.0}),
                                 o.fmu.exitInitializationMode()),
     "the zero s = 0 lies on the imaginary axis: g_n(0) = 0"),
    ("Idob", in_init, lambda o: (o.set(**{"nominal_num[9]": 1.0, "nominal_den[4]": 1.0,
                                          "nominal_den[5]": 1.0, "nominal_den[6]": 2.0,
                                          "nominal_den[7]": 2.0, "nominal_den[8]": 1.0,
                                          "nominal_den[9]": 1.0}),
                                 o.fmu.exitInitializationMode()),
     "the pole s = 0 \u00b1 1j lies on the imaginary axis"),     # (s^2 + 1)^2 (s + 1): repeated
    ("Idob", in_init, lambda o: (o.set(alpha=1e-30), o.fmu.exitInitializationMode()),
     "F_y = q/g_n from alpha = 1e-30, K = -0.5, zero = -2.2, T1 = 1.2, T2 = 20.0: "),
    ("Idob", in_init, lambda o: (o.set(**{"nominal_num[9]": 1.0, "nominal_den[8]": 2.0,
                                          "nominal_den[9]": 1.0, "alpha": 1e-30}),
                                 o.fmu.exitInitializationMode()),
     "F_y = q/g_n from alpha = 1e-30 and nominal_num, nominal_den: "),
    # the MPC's model in the coefficient form
    ("MpcPrefilter", in_init, lambda o: (o.set(**{"g11_den[9]": 1.0, "g11_K": 2.0}),
                                         o.fmu.exitInitializationMode()),
     "g11_K = 2.0 contradicts g11_den[9] = 1.0"),
    ("MpcPrefilter", in_init, lambda o: (o.set(**{"g12_num[9]": 1.0, "g12_den[8]": 1.0,
                                                  "g12_den[9]": -0.5}),
                                         o.fmu.exitInitializationMode()),
     "g12: unstable pole s = 0.5 (right half-plane)"),
    ("MpcPrefilter", in_init, lambda o: (o.set(**{"g21_num[9]": 1.0, "g21_den[8]": 1e5,
                                                  "g21_den[9]": 1.0}),
                                         o.fmu.exitInitializationMode()),
     "g21: the bound on the model's settling time reaches"),
    # the plant's elements in the coefficient form
    ("GrindingCircuit", in_init, lambda o: (o.set(**{"g11_den[9]": 1.0, "g11_K": 2.0}),
                                            o.fmu.exitInitializationMode()),
     "g11_K = 2.0 contradicts g11_den[9] = 1.0"),
    ("GrindingCircuit", in_init, lambda o: (o.set(**{"g12_num[9]": 1.0}),
                                            o.fmu.exitInitializationMode()),
     "g12_num[9] = 1.0 is set but every g12_den[i] is 0"),
    ("GrindingCircuit", in_init, lambda o: (o.set(**{"g21_num[9]": 1.0, "g21_den[8]": 2.0,
                                                     "g21_den[9]": -1.0}),
                                            o.fmu.exitInitializationMode()),
     "g21: unstable pole s = 0.5 (right half-plane)"),
    ("GrindingCircuit", in_init, lambda o: (o.set(**{"g22_num[7]": 1.0, "g22_den[8]": 1.0,
                                                     "g22_den[9]": 1.0}),
                                            o.fmu.exitInitializationMode()),
     "g22: deg N = 2 > deg D = 1 makes the element improper"),
    ("GrindingCircuit", in_init, lambda o: (o.set(**{"g11_num[9]": 1.0, "g11_den[9]": 1.0,
                                                     "g11_delay": 0.0}),
                                            o.fmu.exitInitializationMode()),
     "g11: without a delay an element of relative degree 0 passes u straight to y"),
    ("GrindingCircuit", in_init, lambda o: (o.set(g12_T1=-1.0), o.fmu.exitInitializationMode()),
     "g12_T1 must be >= 0"),
    ("GrindingCircuit", in_init,
     lambda o: (o.set(g21_delay=-0.5), o.fmu.exitInitializationMode()), "g21_delay must be >= 0"),
    ("FuzzyPrefilter", in_init,
     lambda o: (o.set(sample_time=-1.0), o.fmu.exitInitializationMode()),
     "sample_time must be finite and >= 0"),
    ("Excitation", in_init,
     lambda o: (o.set(n1_noise_period=0.0), o.fmu.exitInitializationMode()),
     "n1_noise_period must be > 0"),
    ("Idob", started, lambda o: o.fmu.doStep(0.0, 0.0), "step size must be finite and > 0"),
    ("Idob", started, lambda o: o.fmu.doStep(0.0, -0.1), "step size must be finite and > 0"),
    ("Idob", started, lambda o: o.fmu.doStep(5.0, 0.1),
     "currentCommunicationPoint 5.0 is not the FMU's current time 0.0"),
    ("Idob", lambda o: None, lambda o: o.fmu.doStep(0.0, 0.1),
     "fmi2DoStep is not allowed in state instantiated"),
    ("Idob", lambda o: None, lambda o: o.fmu.exitInitializationMode(),
     "fmi2ExitInitializationMode is not allowed in state instantiated"),
    ("Idob", started, lambda o: o.fmu.setupExperiment(startTime=0.0),
     "fmi2SetupExperiment is not allowed in state stepComplete"),
    ("Idob", started, lambda o: o.set(alpha=3.0), "parameter alpha is fixed"),
    ("FuzzyPrefilter", started, lambda o: o.set(GU=math.nan), "GU must be finite"),
    ("FuzzyPrefilter", in_init, lambda o: o.set(output_span=3), "output_span must be in [1, 2]"),
    ("FuzzyPrefilter", started, lambda o: o.set(inference=1), "parameter inference is fixed"),
    ("Idob", lambda o: None, lambda o: o.get("u"), "outputs can be read from initialization mode"),
    ("Idob", started, lambda o: o.fmu.setReal([o.vr["u"]], [1.0]), "u is an output"),
    ("Idob", started, lambda o: o.fmu.setInteger([o.vr["alpha"]], [1]),
     "(alpha) is a float, not a int"),
    ("Idob", started, lambda o: o.fmu.getReal([999]), "unknown value reference 999"),
]


@pytest.mark.parametrize("name, prepare, call, message", ERROR_CASES,
                         ids=[f"{c[0]}-{c[3][:40]}" for c in ERROR_CASES])
def test_errors_return_an_error_status_and_a_log_line(open_fmu, name, prepare, call, message):
    o = open_fmu(name)
    prepare(o)
    assert status_of(call, o) == fmi2Error
    assert any(message in text for text in o.texts()), o.texts()
    # the FMU lives on: a valid call still succeeds (FMPy would raise otherwise)
    value = o.fmu.getReal([o.vr[COMPONENTS[name].parameters[0].name]])
    assert len(value) == 1 and math.isfinite(value[0])


def test_rejected_input_loses_nothing(open_fmu):
    o = open_fmu("Idob")
    o.start(0.0)
    o.set(u0=0.25, y=0.0)
    before = o.get("u", "d_hat")
    assert status_of(lambda: o.set(y=math.nan)) == fmi2Error
    assert o.get("y") == [0.0] and o.get("u", "d_hat") == before
    o.fmu.doStep(0.0, 0.1)  # and the run goes on


def test_invalid_design_can_be_fixed_in_initialization_mode(open_fmu):
    o = open_fmu("Idob")
    in_init(o)
    o.set(alpha=-1.0)
    assert status_of(o.fmu.exitInitializationMode) == fmi2Error
    o.set(alpha=4.0)
    o.fmu.exitInitializationMode()
    o.fmu.doStep(0.0, 0.1)


def test_invalid_state_is_refused_and_changes_nothing(open_fmu):
    o = open_fmu("FuzzyPrefilter")
    o.start(0.0)
    for k in range(20):
        o.set(r=0.5, y=0.01 * k)
        o.fmu.doStep(k * 0.1, 0.1)
    good = o.fmu.getFMUstate()
    before = o.get("u0")
    import json
    state = json.loads(o.fmu.serializeFMUstate(good).decode())
    for broken, message in (({**state, "fmi_state": "bogus"}, "unknown FMI state 'bogus'"),
                            ({k: v for k, v in state.items() if k != "inputs"},
                             "has no entry 'inputs'"),
                            ({**state, "inputs": [0.0]}, "inputs must have 2 entries"),
                            ({**state, "parameters": {**state["parameters"], "GE": "x"}},
                             "parameter GE is a float")):
        bad = o.fmu.deSerializeFMUstate(json.dumps(broken).encode())
        assert status_of(o.fmu.setFMUstate, bad) == fmi2Error
        assert any(message in text for text in o.texts()), (message, o.texts()[-1:])
        assert o.get("u0") == before and o.get("GE") == [5.5]
    o.set(r=0.5, y=0.2)
    o.fmu.doStep(2.0, 0.1)     # still running


def test_tunable_parameters_change_together_or_not_at_all(open_fmu):
    o = open_fmu("Idob")
    o.start(0.0, {"u_min": -1.0, "u_max": 1.0})
    # each pair is valid only as a whole: written one by one, the first would fail
    o.set_many = lambda **values: o.fmu.setReal([o.vr[n] for n in values], list(values.values()))
    o.set_many(u_min=20.0, u_max=30.0)
    assert o.get("u_min", "u_max") == [20.0, 30.0]
    assert status_of(lambda: o.set_many(u_min=-2.0, u_max=-5.0)) == fmi2Error
    assert o.get("u_min", "u_max") == [20.0, 30.0]
    o.set(u0=0.0, y=0.0)
    assert o.get("u") == [20.0]      # the block kept the valid limits too


def test_last_successful_time_follows_a_restored_state(open_fmu):
    import ctypes
    o = open_fmu("Excitation")
    o.start(0.0)
    for k in range(21):
        o.fmu.doStep(k * 0.1, 0.1)
    state = o.fmu.getFMUstate()
    for k in range(21, 31):
        o.fmu.doStep(k * 0.1, 0.1)
    value = ctypes.c_double()
    o.fmu.fmi2GetRealStatus(o.fmu.component, 2, ctypes.byref(value))   # fmi2LastSuccessfulTime
    assert value.value == pytest.approx(3.1)
    o.fmu.setFMUstate(state)
    o.fmu.fmi2GetRealStatus(o.fmu.component, 2, ctypes.byref(value))
    assert value.value == pytest.approx(2.1)


FRESH_PARAMETERS = {"GrindingCircuit": {"g11_delay": 3.3}, "Idob": {"alpha": 7.0, "delay": 2.5},
                    "FuzzyPrefilter": {"GU": -0.2, "sample_time": 0.5},
                    "Excitation": {"r1_step_amplitude": 1.0, "n1_noise_std": 0.1},
                    "MpcPrefilter": {"Np": 30, "Nc": 5, "du_max": 0.5}}


@pytest.mark.parametrize("name", sorted(FRESH_PARAMETERS))
def test_fresh_is_the_block_built_again_from_its_parameters(name):
    """``fresh()`` shares a used block's design: what it then does is what a new block does."""
    from components.system import BLOCK_TYPES
    parameters, block_type = FRESH_PARAMETERS[name], BLOCK_TYPES[name]
    used = block_type.from_parameters(parameters, 1.5)
    inputs_of_k = random_inputs(name, 3, 40)
    for k in range(40):
        used.do_step(1.5 + k * 0.3, 0.3, list(inputs_of_k(k)))
    fresh, new = used.fresh(), block_type.from_parameters(parameters, 1.5)
    assert fresh.to_state() == new.to_state()
    for k in range(60):
        inputs = list(inputs_of_k(k % 40))
        assert fresh.evaluate(inputs) == new.evaluate(inputs)
        fresh.do_step(1.5 + k * 0.3, 0.3, inputs)
        new.do_step(1.5 + k * 0.3, 0.3, inputs)
    assert fresh.to_state() == new.to_state()
