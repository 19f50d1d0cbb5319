"""Eq. (1) in the Idob FMUs: the coefficient form ``nominal_num[1..9]``, ``nominal_den[1..9]``.

DESIGN 13 and components/runtime/coefficients.py. Known answers, in the Python and
the native FMU alike:

- on the nominal plant ``d_hat`` is zero to 1e-12 for models with two real RHP zeros,
  a complex RHP pair and more (the plant's output computed by scipy's exact
  zero-order-hold discretisation, an oracle used only here);
- under an output step ``d`` the estimate settles at ``d / g_n(0)`` (``F_y(0)``);
- the plant FMU with elements in coefficient form (plants/complex_rhp_third_order.toml:
  a complex RHP zero pair over a third-order lag) answers input steps as scipy's
  oracle does, to 1e-12, and its closed loop with Idobs in coefficient form is the
  same in both FMU sets;
- the paper's matrices in coefficient form (the Idobs' g11 and g22, the plant's four
  elements, the MpcPrefilter's model) equal the section 5 form to 1e-12 on every output
  of both FMU sets, in both closed loops.

The refusals (a contradictory setting names both parameters, a model its root) are
rows of tests/test_fmus.py's ERROR_CASES, run on both sets.
"""

import numpy as np
import pytest
import scipy.signal

from components.configure import mpc_model_values
from components.cosim.description import fmu_folder, loop_system
from components.cosim.master import simulate
from components.plant_file import PLANTS, load_plant
from components.runtime.coefficients import coefficient_values
from components.runtime.plant import NOMINAL, REAL, element_transfer_function
from components.system import FIG6_EXCITATION, FUZZY_LOOP, MPC_LOOP, loop_parameters
from eq1_models import MODELS, coefficient_settings
from fmi_helpers import Opened

H = 0.1


def nominal_response(num, den, delay, u):
    """``g[u]`` at ``t_k = k H`` for ``u`` held on ``[t_k, t_k+1)``: exact ZOH (scipy); the
    output at ``t_k`` includes the feedthrough of ``u_k`` (``g`` proper)."""
    A, B, C, D = scipy.signal.tf2ss(num, den)
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), H, "zoh")
    lag = int(round(delay / H))
    assert lag * H == pytest.approx(delay, abs=1e-12)       # the oracle needs a whole lag
    x, y = np.zeros(A.shape[0]), []
    for k in range(len(u)):
        v = u[k - lag] if k >= lag else 0.0
        y.append(float(Cd[0] @ x + Dd[0, 0] * v))
        x = Ad @ x + Bd[:, 0] * v
    return np.array(y)


def idob_run(extracted_fmu, parameters, u0, y):
    """``(u, d_hat)`` of the Idob FMU before each step, inputs ``u0[k], y[k]``."""
    o = Opened(*extracted_fmu, "idob")
    try:
        o.start(0.0, parameters)
        rows = []
        for k in range(len(u0)):
            o.set(u0=float(u0[k]), y=float(y[k]))
            rows.append(o.get("u", "d_hat"))
            o.fmu.doStep(k * H, H)
        return np.array(rows)
    finally:
        o.close()


@pytest.fixture(params=["python", "native"])
def fmu_set(request):
    return request.param


@pytest.fixture
def idob_fmu(fmu_set, extracted, native):
    return (extracted if fmu_set == "python" else native)["Idob"]


GENERAL = PLANTS / "complex_rhp_third_order.toml"


@pytest.mark.parametrize("label", list(MODELS))
def test_the_estimate_is_zero_on_the_nominal_plant(idob_fmu, label):
    num, den, delay = MODELS[label][:3]
    u0 = np.repeat(np.random.default_rng(5).uniform(-1.0, 1.0, 60), 5)      # 300 steps
    y = nominal_response(num, den, delay, u0)
    parameters = {**coefficient_settings(num, den), "delay": delay, "alpha": 1.5,
                  "enabled": False}
    rows = idob_run(idob_fmu, parameters, u0, y)
    assert np.ptp(y) > 0.1                                  # the plant really moved
    assert np.array_equal(rows[:, 0], u0)                   # enabled = false: u = u0
    assert np.max(np.abs(rows[:, 1])) < 1e-12


@pytest.mark.parametrize("label", list(MODELS))
def test_the_estimate_of_an_output_disturbance_is_f_y_of_it(idob_fmu, label):
    """y = g_n[u] + d with d held between samples: d_hat = F_y[d], F_y the Python design's
    (known answers in tests/test_eq1.py) simulated by scipy, so the native FMU's own Eq. (1)
    design is checked against it at every frequency the random d excites."""
    from components.runtime.idob_design import design_eq1
    num, den, delay = MODELS[label][:3]
    rng = np.random.default_rng(8)
    u0 = np.repeat(rng.uniform(-1.0, 1.0, 40), 5)
    d = np.repeat(rng.uniform(-0.5, 0.5, 100), 2)
    y = nominal_response(num, den, delay, u0) + d
    parameters = {**coefficient_settings(num, den), "delay": delay, "alpha": 1.5,
                  "enabled": False}
    rows = idob_run(idob_fmu, parameters, u0, y)
    design = design_eq1(num, den, delay, 1.5)
    expected = nominal_response(design.fy_num, design.fy_den, 0.0, d)
    assert np.ptp(expected) > 0.1
    assert np.max(np.abs(rows[:, 1] - expected)) < 1e-9 * max(1.0, np.max(np.abs(expected)))


@pytest.mark.parametrize("label", ["two real RHP zeros", "complex RHP pair"])
def test_an_output_step_is_estimated_at_its_static_gain(idob_fmu, label):
    num, den, delay = MODELS[label][:3]
    steps, d = 1500, 0.3
    u0 = np.zeros(steps)
    y = np.where(np.arange(steps) >= 50, d, 0.0)            # d at the output from t = 5 s
    parameters = {**coefficient_settings(num, den), "delay": delay, "alpha": 1.5,
                  "enabled": False}
    rows = idob_run(idob_fmu, parameters, u0, y)
    assert rows[-1, 1] == pytest.approx(d * den[-1] / num[-1], rel=1e-9)    # d / g_n(0)
    assert np.max(np.abs(rows[:50, 1])) == 0.0


@pytest.mark.parametrize("channel", [1, 2])
def test_a_plant_in_coefficient_form_answers_steps_as_the_oracle(
        extracted, native, fmu_set, channel):
    plant = load_plant(GENERAL)
    assert plant.nominal["g11"].parameters is None           # really the coefficient form
    steps = 600
    u = np.where(np.arange(steps) >= 10, 1.0, 0.0)
    o = Opened(*(extracted if fmu_set == "python" else native)["GrindingCircuit"], "plant")
    try:
        o.start(0.0, plant.plant_values("nominal"))
        rows = []
        for k in range(steps):
            o.set(**{f"u{channel}": float(u[k])})
            rows.append(o.get("y1", "y2"))
            o.fmu.doStep(k * H, H)
    finally:
        o.close()
    rows = np.array(rows)
    for i in (1, 2):
        element = plant.nominal[f"g{i}{channel}"]
        expected = nominal_response(element.num, element.den, element.delay, u)
        assert np.ptp(expected) > 0.1
        assert np.max(np.abs(rows[:, i - 1] - expected)) < 1e-12


def test_the_loop_on_a_plant_in_coefficient_form_is_the_same_in_both_sets(fmu_dir):
    plant = load_plant(GENERAL)
    parameters = loop_parameters(excitation=dict(r1_step_amplitude=0.05, r1_step_time=5.0,
                                                 d_out2_step_amplitude=0.05,
                                                 d_out2_step_time=40.0))
    parameters["plant"] = plant.plant_values("nominal")
    for i in (1, 2):
        parameters[f"idob{i}"] = {"alpha": 5.0, **plant.idob_values(i)}
    runs = [simulate(loop_system(fmu_folder(fmu_dir, s), parameters), H, 100.0)
            for s in ("python", "native")]
    assert np.ptp(runs[0]["idob2.d_hat"]) > 1e-3
    for name in runs[0].dtype.names:
        assert np.max(np.abs(runs[1][name] - runs[0][name])) <= 1e-9, name


def section5_as_coefficients(parameters: dict) -> dict:
    """``parameters`` (a nominal plant; an MPC's model, the real matrix) with the Idobs' g11,
    g22, the plant's elements and the MPC's model replaced by the coefficient form, every
    K, zero, T1, T2 back at its default."""
    changed = {name: dict(values) for name, values in parameters.items()}
    models = [(f"idob{i}", "", "nominal", NOMINAL[f"g{i}{i}"]) for i in (1, 2)]
    models += [("plant", f"{e}_", e, NOMINAL[e]) for e in NOMINAL]
    models += [("mpc", f"{e}_", e, REAL[e]) for e in REAL if "mpc" in parameters]
    for instance, head, prefix, element in models:
        for name in ("K", "zero", "T1", "T2"):
            changed[instance].pop(f"{head}{name}", None)
        num, den, delay = element_transfer_function(element)
        changed[instance].update(coefficient_values(prefix, num, den))
        changed[instance][f"{head}delay"] = delay
    return changed


@pytest.mark.parametrize("fmu_set", ["python", "native"])
@pytest.mark.parametrize("topology", [FUZZY_LOOP, MPC_LOOP], ids=["fuzzy", "mpc"])
def test_the_papers_elements_in_coefficient_form_equal_the_section5_form(
        fmu_dir, fmu_set, topology):
    excitation = dict(FIG6_EXCITATION, r1_step_amplitude=0.02, r1_step_time=20.0,
                      d_out2_step_amplitude=0.01, d_out2_step_time=60.0)
    parameters = loop_parameters(excitation=excitation, topology=topology, plant_elements=NOMINAL,
                                 mpc_extra=mpc_model_values(REAL))
    # g22, the nominal plant and the real MPC model are not the defaults: a form ignored
    # would show
    assert parameters["idob2"]["K"] == NOMINAL["g22"].K != NOMINAL["g11"].K   # Idob: g11
    assert parameters["plant"]["g11_K"] == NOMINAL["g11"].K != REAL["g11"].K
    assert topology is FUZZY_LOOP or parameters["mpc"]["g11_K"] == REAL["g11"].K
    folder = fmu_folder(fmu_dir, fmu_set)
    section5 = simulate(loop_system(folder, parameters, topology), H, 150.0)
    coefficients = simulate(loop_system(folder, section5_as_coefficients(parameters),
                                        topology), H, 150.0)
    names = section5.dtype.names
    assert coefficients.dtype.names == names and len(names) > 8
    assert np.ptp(section5["idob2.d_hat"]) > 1e-3
    for name in names:
        assert np.max(np.abs(coefficients[name] - section5[name])) <= 1e-12, name
