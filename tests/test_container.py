"""IdobFuzzyLoop.fmu (issue 12, deliverable 4): the whole loop as one FMPy container FMU.

FMPy's container steps every instance, then runs its connections in the written order
(Gauss-Seidel order here), so on the Fig. 6 case it must equal the master's
"gauss-seidel" mode on the same native FMUs, and differ from "jacobi".
"""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.native.container import INPUTS, OUTPUTS, STEP_SIZE, parameter_map
from components.system import FIG6_EXCITATION, loop_parameters

TOLERANCE = 1e-9
STOP = 300.0
RECORD = {"y1": "plant.y1", "y2": "plant.y2", "u1": "idob1.u", "u2": "idob2.u",
          "d_hat1": "idob1.d_hat", "d_hat2": "idob2.d_hat"}


@pytest.fixture(scope="module")
def container(native_dir):
    return native_dir / "IdobFuzzyLoop.fmu"


def test_valid_and_self_contained(container):
    assert validate_fmu(str(container)) == []
    md = read_model_description(str(container))
    assert not md.coSimulation.needsExecutionTool
    by = {c: sorted(v.name for v in md.modelVariables if v.causality == c)
          for c in ("input", "output", "parameter")}
    assert by["input"] == sorted(INPUTS) == sorted(["r1", "r2", "d_in1", "d_in2",
                                                    "d_out1", "d_out2"])
    assert by["output"] == sorted(OUTPUTS) == sorted(RECORD)
    assert {"alpha1", "alpha2", "GE1", "GCE1", "GU1", "GE2", "GCE2", "GU2"} <= set(by["parameter"])
    assert set(by["parameter"]) == set(parameter_map())
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps == {"y1": ["d_out1"], "y2": ["d_out2"], "u1": [], "u2": [], "d_hat1": [],
                    "d_hat2": []}
    with zipfile.ZipFile(container) as zf:
        members = set(zf.namelist())
        config = json.loads(zf.read("resources/container.json"))
    for binary in ("linux64/container_fmu.so", "win64/container_fmu.dll",
                   "darwin64/container_fmu.dylib"):
        assert f"binaries/{binary}" in members
    assert [c["name"] for c in config["components"]] == ["excitation", "plant", "fuzzy1",
                                                         "fuzzy2", "idob1", "idob2"]
    assert config["parallelDoStep"] is False and config["fixedStepSize"] == STEP_SIZE
    assert all(c["variableType"] == "Float64" for c in config["connections"])


def _fig6_container(container):
    t = np.arange(round(STOP / STEP_SIZE) + 1) * STEP_SIZE
    signals = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in INPUTS])
    signals["time"] = t
    signals["d_in1"] = signals["d_in2"] = 0.1 * np.sin(0.01 * t)
    return simulate_fmu(str(container), stop_time=STOP, step_size=STEP_SIZE,
                        output_interval=STEP_SIZE, input=signals, output=list(RECORD))


def test_fig6_equals_gauss_seidel_master(container, native_dir):
    result = _fig6_container(container)
    system = loop_system(native_dir, loop_parameters(excitation=FIG6_EXCITATION))
    runs = {mode: simulate(system, STEP_SIZE, STOP, mode=mode, record=list(RECORD.values()))
            for mode in ("gauss-seidel", "jacobi")}
    gs = runs["gauss-seidel"]
    assert len(result) == len(gs) and np.allclose(result["time"], gs["time"], rtol=0, atol=1e-9)
    errors = {name: float(np.max(np.abs(result[name] - gs[source])))
              for name, source in RECORD.items()}
    assert max(errors.values()) <= TOLERANCE, errors
    assert max(abs(gs["plant.y2"])) > 0.01                    # the disturbance is felt
    # and it is not the Jacobi mode (FMPy's container propagates in connection order)
    assert np.max(np.abs(result["y2"] - runs["jacobi"]["plant.y2"])) > 1e-5


def test_parameters_reach_the_instances(container):
    """alpha1 on the container is alpha of idob1: a different alpha changes d_hat1."""
    t = np.arange(0, 101) * 1.0
    signals = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in INPUTS])
    signals["time"], signals["d_in1"] = t, 0.1
    runs = [simulate_fmu(str(container), stop_time=100.0, step_size=STEP_SIZE, input=signals,
                         output_interval=1.0, output=["d_hat1"], start_values=start)
            for start in ({}, {"alpha1": 5.0})]
    assert np.max(np.abs(runs[0]["d_hat1"] - runs[1]["d_hat1"])) > 1e-4
