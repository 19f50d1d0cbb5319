"""The grinding-circuit plant (DESIGN section 4)."""

import math

import numpy as np
import pytest

from components.runtime.plant import INTERFACE, NOMINAL, REAL, ElementParameters, GrindingCircuit
from conftest import sopdt_step

# the paper's two matrices, Section IV: K, zero, T1, T2, delay
PAPER = {
    "nominal": {"g11": (-0.5, -2.2, 1.2, 20, 8.5), "g12": (0.057, 70, 1.8, 17, 1.5),
                "g21": (2.67, 0, 14, 2, 6.0), "g22": (0.91, -4.8, 3.6, 2.2, 0.8)},
    "real": {"g11": (-0.45, -1.8, 0.9, 17, 9.0), "g12": (0.06, 64, 2, 20, 1.8),
             "g21": (3.15, 0, 16, 2.5, 6.4), "g22": (1.05, -5, 4, 2.8, 1.1)},
}


@pytest.mark.parametrize("label, table", [("nominal", NOMINAL), ("real", REAL)])
def test_parameter_sets_are_the_papers(label, table):
    for name, values in PAPER[label].items():
        assert table[name] == ElementParameters(*map(float, values))


def test_plant_default_is_the_real_plant():
    defaults = INTERFACE.defaults()
    assert defaults["g11_K"] == -0.45 and defaults["g22_delay"] == 1.1


def step_plant(plant, H, steps, u, d_in=(0.0, 0.0), d_out=(0.0, 0.0), n=(0.0, 0.0)):
    rows = []
    for k in range(steps + 1):
        t = k * H
        inputs = [u[0], u[1], d_in[0], d_in[1], d_out[0], d_out[1], n[0], n[1]]
        rows.append(plant.evaluate(inputs))
        plant.do_step(t, H, inputs)
    return np.arange(steps + 1) * H, np.array(rows)


@pytest.mark.parametrize("H", [0.1, 0.37])
@pytest.mark.parametrize("column", [0, 1])
def test_mimo_step_response_is_the_analytic_one(H, column):
    plant = GrindingCircuit()
    u = [1.0 if j == column else 0.0 for j in (0, 1)]
    t, rows = step_plant(plant, H, int(150 / H), u)
    for i in (0, 1):
        expected = sopdt_step(REAL[f"g{i + 1}{column + 1}"], t)
        assert np.max(np.abs(rows[:, i] - expected)) < 1e-12


def test_input_disturbance_acts_like_u_and_output_terms_add_directly():
    a, b = GrindingCircuit(), GrindingCircuit()
    _, with_u = step_plant(a, 0.37, 200, (0.3, -0.2))
    _, with_d = step_plant(b, 0.37, 200, (0.0, 0.0), d_in=(0.3, -0.2))
    np.testing.assert_array_equal(with_u, with_d)
    plant = GrindingCircuit()
    y1, y2, y1m, y2m = plant.evaluate([5.0, 5.0, 5.0, 5.0, 0.25, -0.5, 0.01, 0.02])
    assert (y1, y2, y1m, y2m) == (0.25, -0.5, 0.26, -0.48)  # relaxed: u has no feedthrough


def test_outputs_declare_only_output_disturbance_and_noise_dependencies():
    deps = {p.name: set(p.depends_on) for p in INTERFACE.outputs}
    assert deps == {"y1": {"d_out1"}, "y2": {"d_out2"}, "y1_meas": {"d_out1", "n1"},
                    "y2_meas": {"d_out2", "n2"}}


@pytest.mark.parametrize("name, value, message", [
    ("g12_T1", -1.0, "g12_T1 must be >= 0"),
    ("g21_delay", -0.5, "g21_delay must be >= 0"),
    ("g22_T2", -3.0, "g22_T2 must be >= 0"),
    ("g11_K", math.nan, "g11_K must be finite"),
])
def test_invalid_plant_parameters_are_refused(name, value, message):
    with pytest.raises(ValueError, match=message):
        GrindingCircuit.from_parameters({name: value})


@pytest.mark.parametrize("k, name", list(enumerate(INTERFACE.input_names)))
def test_non_finite_plant_inputs_name_the_signal(k, name):
    inputs = [0.0] * 8
    inputs[k] = math.nan
    plant = GrindingCircuit()
    with pytest.raises(ValueError, match=f"input {name} must be finite"):
        plant.do_step(0.0, 0.1, inputs)
    with pytest.raises(ValueError, match=f"input {name} must be finite"):
        plant.evaluate(inputs)


def test_feedthrough_element_without_delay_is_refused():
    # T2 = 0 with a zero: relative degree 0; without a delay u would reach y at once
    with pytest.raises(ValueError, match="g12: without a delay an element of relative degree 0"):
        GrindingCircuit.from_parameters({"g12_T2": 0.0, "g12_delay": 0.0})
    GrindingCircuit.from_parameters({"g12_T2": 0.0})   # with its delay it is fine
