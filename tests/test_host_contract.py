"""The host contract of DESIGN section 11, one test per reproducer of issue 9.

Each reproducer was answered with fmi2OK and a wrong or non-finite value (or
hung) before; now it is refused with a log message naming the culprit, or
gives the right result, and a refused call changes nothing.
"""

from __future__ import annotations

import json
import signal
import sys
import time

import numpy as np
import pytest
from fmpy.fmi2 import fmi2Error, fmi2OK

from components.cosim.description import loop_system
from components.cosim.master import Master, MasterError
from components.runtime.errors import SimulationInterrupted
from components.system import FIG6_EXCITATION, loop_parameters
from fmi_helpers import status_of


def step_status(o, t, h):
    return status_of(o.fmu.doStep, t, h)


def logged(o, *words) -> bool:
    """True if one error message of ``o`` contains every word."""
    return any(all(w in text for w in words) for text in o.texts(fmi2Error))


@pytest.fixture
def deadline():
    """Fail, instead of hanging, if a call takes longer than a second."""
    def expire(signum, frame):
        raise TimeoutError("the call took longer than 1 s")
    previous = signal.signal(signal.SIGALRM, expire)
    start = time.monotonic()
    signal.setitimer(signal.ITIMER_REAL, 5.0)
    yield start
    signal.setitimer(signal.ITIMER_REAL, 0.0)
    signal.signal(signal.SIGALRM, previous)
    assert time.monotonic() - start < 1.0


# -- a refused doStep changes nothing -------------------------------------------
def test_refused_plant_step_leaves_the_state_as_it_was(open_fmu):
    refused, clean = open_fmu("GrindingCircuit", "a"), open_fmu("GrindingCircuit", "b")
    for o in (refused, clean):
        o.start(0.0)
        o.set(u1=1.0)
        o.fmu.doStep(0.0, 1.0)
        o.set(u1=2.0)
    assert step_status(refused, 1.0, 1e308) == fmi2Error
    assert logged(refused, "u1 = 2.0")
    for o in (refused, clean):
        o.fmu.doStep(1.0, 20.0)
    assert refused.get("y1", "y2") == clean.get("y1", "y2")
    assert refused.get("y1")[0] == pytest.approx(-0.3655, abs=5e-5)


def test_refused_idob_step_leaves_the_state_as_it_was(open_fmu):
    refused, clean = open_fmu("Idob", "a"), open_fmu("Idob", "b")
    for o in (refused, clean):
        o.start(0.0)
        for k in range(10):
            o.set(u0=0.1 * k, y=0.05 * k)
            o.fmu.doStep(0.5 * k, 0.5)
        o.set(u0=0.3, y=-0.2)
    assert step_status(refused, 5.0, 1e308) == fmi2Error
    for o in (refused, clean):
        o.fmu.doStep(5.0, 20.0)
    assert refused.get("u", "d_hat") == clean.get("u", "d_hat")
    assert clean.get("d_hat") != [0.0]


# -- parameters that realise into non-finite numbers ----------------------------
@pytest.mark.parametrize("model, parameters, named", [
    ("GrindingCircuit", {"g11_T2": 5e-324}, "g11_T2 = 5e-324"),
    ("GrindingCircuit", {"g22_T1": 1e-300, "g22_T2": 1e-300}, "g22_T1 = 1e-300"),
    ("Idob", {"alpha": 5e-324}, "alpha = 5e-324"),
    ("Idob", {"order": 9}, "order must be in [0, 8]"),
    ("Excitation", {"r1_step_amplitude": 1e308, "r1_sine_amplitude": 1e308}, "r1"),
])
def test_degenerate_parameters_are_refused_by_name(open_fmu, model, parameters, named):
    o = open_fmu(model)
    o.fmu.setupExperiment(startTime=0.0)
    o.fmu.enterInitializationMode()
    statuses = [status_of(lambda: o.set(**{name: value})) for name, value in parameters.items()]
    if fmi2Error not in statuses:
        assert status_of(o.fmu.exitInitializationMode) == fmi2Error
    assert logged(o, named), o.texts()


@pytest.mark.parametrize("model, inputs, named", [
    ("GrindingCircuit", {"d_out1": 1e308, "n1": 1e308}, "n1 = 1e+308"),
    ("Idob", {"u0": 0.0, "y": 1.7e308}, "y = 1.7e+308"),
])
def test_inputs_that_overflow_an_output_are_refused(open_fmu, model, inputs, named):
    o = open_fmu(model)
    o.start(0.0)
    outputs = [p.variable.name for p in o.model_description.outputs]
    before = o.get(*outputs)
    assert status_of(lambda: o.fmu.setReal([o.vr[n] for n in inputs], list(inputs.values()))) \
        == fmi2Error
    assert logged(o, named, "non-finite")
    assert o.get(*outputs) == before and all(np.isfinite(before))
    assert o.get(*inputs) == [0.0] * len(inputs)      # nothing was applied


def test_a_refused_call_that_sets_a_parameter_and_an_input_changes_neither(open_fmu):
    o = open_fmu("Idob")
    o.start(0.0)
    o.fmu.doStep(0.0, 0.1)
    names = ["u_max", "y"]                # a tunable parameter, and an input that overflows
    before = o.get("u_max", "y", "u", "d_hat")
    assert status_of(lambda: o.fmu.setReal([o.vr[n] for n in names], [0.5, 1.7e308])) \
        == fmi2Error
    assert logged(o, "y = 1.7e+308", "non-finite"), o.texts()
    assert o.get("u_max", "y", "u", "d_hat") == before        # u_max kept its value too
    o.fmu.doStep(0.1, 0.1)                                   # and the instance still steps
    assert all(np.isfinite(o.get("u", "d_hat")))


def test_plant_step_that_would_overflow_is_refused_naming_the_input(open_fmu):
    o = open_fmu("GrindingCircuit")
    o.start(0.0)
    o.set(u1=1.7e308, u2=1.7e308)
    assert step_status(o, 0.0, 100.0) == fmi2Error
    assert logged(o, "u1 = 1.7e+308")
    assert o.get("y1", "y2") == [0.0, 0.0]


# -- restored and deserialized states --------------------------------------------
def _serialized(o) -> dict:
    state = o.fmu.getFMUstate()
    text = o.fmu.serializeFMUstate(state).decode()
    o.fmu.freeFMUstate(state)
    return json.loads(text)


def _edit(state: dict, path: str, value):
    *parents, last = path.split(".")
    node = state
    for key in parents:
        node = node[int(key)] if isinstance(node, list) else node[key]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return state


@pytest.mark.parametrize("model, path, value, named", [
    ("Idob", "time", "NaN", "only finite numbers, not"),
    ("GrindingCircuit", "block.g11.v", "Infinity", "only finite numbers, not"),
    ("Idob", "parameters.alpha", KeyError, "missing ['alpha']"),
    ("Idob", "parameters.order", 2.0, "parameter order is a int"),
    ("Idob", "parameters.order", 2**31 - 1, "order must be in [0, 8]"),
    ("Idob", "parameters.enabled", 1, "parameter enabled is a bool"),
    ("GrindingCircuit", "block.g12.x", [0.0], "g12.x must have 2 entries"),
    ("GrindingCircuit", "block.g12.pending", [[1.0, "a"]], "g12.pending[0][1]"),
    ("FuzzyPrefilter", "block.u0", None, "fuzzy.u0 must be a number"),
    ("FuzzyPrefilter", "block.clock.next_index", -1, "next_index = -1"),
    ("Excitation", "inputs", [1.0], "inputs must have 0 entries"),
    ("Excitation", "start_time", "soon", "start_time must be a number"),
    ("Excitation", "surprise", 1.0, "unknown"),
    ("Idob", "block.held", [0.0, 1e309], "only finite numbers, not"),
])
def test_corrupted_states_are_refused_and_change_nothing(open_fmu, model, path, value, named):
    o = open_fmu(model)
    o.start(0.0)
    outputs = [p.variable.name for p in o.model_description.outputs]
    inputs = [p.name for p in o.model_description.modelVariables if p.causality == "input"]
    for k in range(30):
        o.set(**{name: 0.01 * (k + j) for j, name in enumerate(inputs)})
        o.fmu.doStep(0.1 * k, 0.1)
    before = o.get(*outputs)
    state = _serialized(o)
    if isinstance(value, str) and value in ("NaN", "Infinity"):
        text = json.dumps(_edit(state, path, 1234.5)).replace("1234.5", value)
    elif value == [0.0, 1e309]:
        text = json.dumps(_edit(state, path, [0.0, 1234.5])).replace("1234.5", "Infinity")
    else:
        text = json.dumps(_edit(state, path, value))
    handle = status = None
    try:
        handle = o.fmu.deSerializeFMUstate(text.encode())
    except Exception:   # noqa: BLE001 - FMPy raises FMICallException: refused at parse
        status = fmi2Error
    if handle is not None:
        status = status_of(o.fmu.setFMUstate, handle)
    assert status == fmi2Error
    assert logged(o, named), o.texts(fmi2Error)[-1:]
    assert o.get(*outputs) == before
    o.fmu.doStep(3.0, 0.1)        # still usable, at its own time


# -- communication points and the stop time -------------------------------------
def test_wrong_communication_point_is_refused_whatever_the_step(open_fmu):
    o = open_fmu("FuzzyPrefilter")
    o.start(0.0)
    assert step_status(o, 0.5, 1e9) == fmi2Error
    assert logged(o, "currentCommunicationPoint 0.5")
    assert step_status(o, 1e-6, 1e9) == fmi2Error
    assert step_status(o, 0.0, 0.5) == fmi2OK      # its own time is still 0


def test_a_step_past_the_stop_time_is_refused(open_fmu):
    o = open_fmu("Excitation")
    o.fmu.setupExperiment(startTime=0.0, stopTime=1.0)
    o.fmu.enterInitializationMode()
    o.fmu.exitInitializationMode()
    for k in range(10):
        o.fmu.doStep(0.1 * k, 0.1)          # ends at 1.0 up to round-off: accepted
    assert step_status(o, 1.0, 0.1) == fmi2Error
    assert logged(o, "after the stop time 1.0")


# -- integer bounds: nothing can hang -----------------------------------------
def test_a_huge_order_is_refused_at_once_by_fmi(open_fmu, deadline):
    o = open_fmu("Idob")
    o.fmu.setupExperiment(startTime=0.0)
    o.fmu.enterInitializationMode()
    assert status_of(lambda: o.set(order=2**31 - 1)) == fmi2Error
    assert logged(o, "order must be in [0, 8], got 2147483647")
    assert status_of(o.fmu.exitInitializationMode) == fmi2OK


def test_a_huge_order_from_an_ssp_binding_is_refused_at_once(fmu_dir, tmp_path, deadline):
    from components.cosim.ssp import Experiment, write_ssp
    from components.cosim.ssp_read import read_ssp
    system = loop_system(fmu_dir, loop_parameters(idob_extra={"order": 2**31 - 1}))
    archive = write_ssp(tmp_path / "huge_order.ssp", system, Experiment(0.0, 1.0, 0.1))
    back, _ = read_ssp(archive, tmp_path / "x")
    with pytest.raises(MasterError) as info:
        with Master(back) as master:
            master.simulate(0.1, 1.0)
    assert info.value.instance == "idob1" and info.value.call == "set parameter order"
    assert any("order must be in [0, 8]" in line for line in info.value.log)


def test_integer_bounds_are_in_the_model_description(extracted):
    from fmpy import read_model_description
    md = read_model_description(str(extracted["Idob"][0]))
    order = next(v for v in md.modelVariables if v.name == "order")
    assert (order.min, order.max) == ("0", "8") or (float(order.min), float(order.max)) == (0, 8)


# -- Ctrl-C stops the run; it is not an FMU failure -----------------------------
@pytest.mark.parametrize("delay", [0.31, 0.57, 0.83])
def test_an_interrupt_stops_the_master_and_keeps_the_results(fmu_dir, delay):
    """A real signal raises KeyboardInterrupt ``delay`` s into a 1500 s run of the Python
    FMUs (15001 points): the master stops with the rows so far, and the same master, run
    again cleanly to 10 points past them, gives those very rows (the clean run repeats
    only the points compared, not all 15001; the stop time changes no row). A 1 s run
    first loads what the FMUs import (about 0.3 s of CPU), so the delay is not spent in
    that first set-up: on a busy machine it ended there, before any row.

    The signal repeats every 50 ms until the master has stopped: CPython runs a signal
    handler in whatever Python code runs, and a KeyboardInterrupt raised inside a garbage
    collector's callback (a weak reference's, say) is printed as unraisable and lost, as
    a real Ctrl-C there would be (seen once on a loaded machine)."""
    system = loop_system(fmu_dir, loop_parameters(excitation=FIG6_EXCITATION))
    armed = [True]

    def interrupt(signum, frame):
        # not again while the master is already handling one (its own except clause)
        if armed[0] and not isinstance(sys.exc_info()[1], KeyboardInterrupt):
            raise KeyboardInterrupt
    previous = signal.signal(signal.SIGALRM, interrupt)
    try:
        with Master(system) as master:
            master.simulate(0.1, 1.0)
            signal.setitimer(signal.ITIMER_REAL, delay, 0.05)
            try:
                master.simulate(0.1, 1500.0)
                raise AssertionError("the run was not interrupted")
            except SimulationInterrupted as stopped:
                armed[0] = False
                error = stopped
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            partial = error.results
            assert 0 < len(partial) < 15001
            clean = master.simulate(0.1, (len(partial) + 10) * 0.1)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    assert str(error).startswith("interrupted at t = ")
    assert len(clean) == len(partial) + 11
    for name in partial.dtype.names:
        assert np.array_equal(partial[name], clean[name][:len(partial)]), name


# -- SSP: one parameter set name for every component ------------------------------
def test_every_binding_uses_the_one_parameter_set_name(fmu_dir, tmp_path):
    import zipfile
    from xml.etree import ElementTree as ET

    from components.cosim.ssp import NS, PARAMETER_SET, Experiment, write_ssp
    from components.cosim.ssp_read import read_ssp
    system = loop_system(fmu_dir, loop_parameters(alpha=(12.0, 17.0)))
    archive = write_ssp(tmp_path / "loop.ssp", system, Experiment(0.0, 10.0, 0.1))
    with zipfile.ZipFile(archive) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    names = {s.get("name") for s in root.iter(f"{{{NS['ssv']}}}ParameterSet")}
    assert names == {PARAMETER_SET}
    # the old form (one set per instance, named after it) still reads the same
    old = tmp_path / "old.ssp"
    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(old, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "SystemStructure.ssd":
                tree = ET.fromstring(data)
                for component in tree.iter(f"{{{NS['ssd']}}}Component"):
                    for s in component.iter(f"{{{NS['ssv']}}}ParameterSet"):
                        s.set("name", component.get("name"))
                data = ET.tostring(tree)
            target.writestr(info, data)
    assert read_ssp(old, tmp_path / "o")[0].parameters == read_ssp(archive, tmp_path / "n")[0] \
        .parameters
    assert read_ssp(old, tmp_path / "o2")[0].parameters["idob2"]["alpha"] == 17.0
