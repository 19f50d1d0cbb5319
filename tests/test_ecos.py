"""ecos (``ecospy``) runs our SSP archive like the Jacobi master (DESIGN sections 8 and 11).

Two layouts of the same six-instance Fig. 6 loop: as :func:`write_ssp` writes
it (the two fuzzy and the two Idob instances share one FMU file each, so ecos
unloads and reloads the library between the instances of a pair), and with
one FMU file per instance. ecos runs in a subprocess (``isolated=True``) so a
crashing engine fails a test instead of pytest. ecos does not stop on FMI
errors (it logs them at debug level), so only the values can tell.
"""

from __future__ import annotations

import importlib.util
import shutil

import numpy as np
import pytest
from fmpy import read_model_description

from components.cosim.description import System, loop_system
from components.cosim.ecos import run_ssp
from components.cosim.master import simulate
from components.cosim.ssp import Experiment, write_ssp
from components.system import loop_parameters

# a guard only (the project installs ecospy); find_spec, not importorskip: importing
# ecospy without libtbb.so.12 preloaded raises OSError, and ecos runs in subprocesses
if importlib.util.find_spec("ecospy") is None:
    pytest.skip("ecospy is not installed", allow_module_level=True)

H, STOP = 0.1, 300.0
COMPARED = ("plant.y1", "plant.y2")
#: one output of every instance with inputs: a constant one names a stuck instance
WATCHED = ("idob1.u", "idob2.u", "fuzzy1.u0", "fuzzy2.u0")


@pytest.fixture(scope="module")
def fig6_system(fmu_dir):
    exc = {"d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.01,
           "d_in2_sine_amplitude": 0.1, "d_in2_sine_frequency": 0.01,
           "r1_step_amplitude": 0.02, "r1_step_time": 50.0}
    # the clip limits never act (|u0| < 0.1) and the plant delay is one more value: they
    # give every instance a bound value off its FMU's default, for the read-back test
    parameters = loop_parameters(alpha=(15.0, 15.0), excitation=exc, idob_extra={"order": 1},
                                 fuzzy_extra={"u_min": -5.0, "u_max": 5.0})
    parameters["plant"] = {"g12_delay": 1.7}
    return loop_system(fmu_dir, parameters)


@pytest.fixture(scope="module")
def jacobi(fig6_system):
    return simulate(fig6_system, H, STOP, mode="jacobi")


def _real_parameters(system: System) -> dict[str, tuple[float, float]]:
    """"instance.parameter" -> (bound value, FMU default) of every bound Real parameter."""
    out = {}
    for instance, values in system.parameters.items():
        variables = {v.name: v for v in
                     read_model_description(str(system.components[instance])).modelVariables}
        for name, value in values.items():
            if variables[name].type == "Real":
                out[f"{instance}.{name}"] = (float(value), float(variables[name].start))
    return out


@pytest.fixture(scope="module", params=["file-per-fmu", "file-per-instance"])
def ecos_run(request, fig6_system, tmp_path_factory):
    """(layout, system, ecos results) for one archive layout of the Fig. 6 loop."""
    folder = tmp_path_factory.mktemp(request.param)
    system = fig6_system
    if request.param == "file-per-instance":
        components = {}
        for instance, fmu in fig6_system.components.items():
            components[instance] = folder / f"{instance}.fmu"
            shutil.copyfile(fmu, components[instance])
        system = System(components, fig6_system.connections, fig6_system.parameters)
        assert len(set(components.values())) == len(components)
    else:
        assert len(set(system.components.values())) == 4   # two instances of two files
    path = write_ssp(folder / "fig6.ssp", system, Experiment(0.0, STOP, H))
    signals = list(COMPARED + WATCHED) + sorted(_real_parameters(system))
    return request.param, system, run_ssp(path, H, STOP, signals, isolated=True)


def test_ecos_equals_the_jacobi_master_on_the_plant_outputs(ecos_run, jacobi):
    layout, _, ecos = ecos_run
    assert len(ecos) == len(jacobi) == round(STOP / H) + 1
    assert np.array_equal(ecos["time"], jacobi["time"])
    assert np.ptp(jacobi["plant.y1"]) > 0.01 and np.ptp(jacobi["plant.y2"]) > 0.01
    stuck = [name for name in WATCHED if np.ptp(ecos[name]) == 0.0]
    for name in COMPARED:
        error = float(np.max(np.abs(ecos[name] - jacobi[name])))
        assert error <= 1e-9, (f"{layout}: ecos {name} off the Jacobi master by {error:.3g}; "
                               f"outputs that never change in ecos: {stuck}")
    assert not stuck, f"{layout}: outputs that never change in ecos: {stuck}"


def test_ecos_binds_the_parameters_of_every_component(ecos_run):
    layout, system, ecos = ecos_run
    bound = _real_parameters(system)
    assert {name.split(".")[0] for name in bound} == set(system.components)
    # every instance has a bound value off the FMU default, so a read-back proves the binding
    assert {n.split(".")[0] for n, (value, default) in bound.items() if value != default} \
        == set(system.components)
    wrong = {name: (float(ecos[name][0]), value) for name, (value, _) in bound.items()
             if not np.all(ecos[name] == value)}
    assert not wrong, f"{layout}: ecos read (got, bound): {wrong}"
