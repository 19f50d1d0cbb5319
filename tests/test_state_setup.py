"""An FMU state is the simulation's state, not the instance's experiment set-up (DESIGN 14).

The issue's reproduction: save the state at 150 s of a run whose stop time is
150 s, restore it into a fresh instance that got no fmi2SetupExperiment (so
no stop time), and step on to 300 s: every step is accepted, and the outputs
equal those of one uninterrupted run. Restored into an instance with a stop
time of its own, that stop time holds. Both FMU sets and the FMI 3.0 editions
of the native ones (their set-up goes to fmi3EnterInitializationMode); the
state moves between instances serialized (an FMU state handle belongs to its
instance: the native FMUs refuse another instance's handle).
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi2 import fmi2Error

from fmi_helpers import status_of

H = 0.3
CASES = {   # model -> (parameters, inputs, outputs)
    "GrindingCircuit": ({}, {"u1": 0.2, "u2": -0.1, "d_out1": 0.05}, ["y1", "y2"]),
    "Idob": ({"alpha": 5.0}, {"u0": 0.3, "y": 0.1}, ["u", "d_hat"]),
}


@pytest.fixture(params=["python", "native", "fmi3"])
def opener(request):
    return request.getfixturevalue({"python": "open_fmu", "native": "open_native",
                                    "fmi3": "open_fmi3"}[request.param])


def _set_up(o, stop_time, parameters=None):
    """Set-up with a stop time, parameters, initialization mode entered (FMI 2 or 3)."""
    if o.api.version == 2:
        o.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
    for key, value in (parameters or {}).items():
        o.set_one(key, value)
    if o.api.version == 2:
        o.fmu.enterInitializationMode()
    else:
        o.fmu.enterInitializationMode(startTime=0.0, stopTime=stop_time)


def _run(o, k_from, k_to, outputs):
    rows = []
    for k in range(k_from, k_to):
        o.fmu.doStep(k * H, H)
        rows.append(o.get(*outputs))
    return rows


def _moved_state(source, target):
    """The state of ``source``, serialized and put into ``target``."""
    if source.api.version == 2:
        state = source.fmu.getFMUstate()
        data = source.fmu.serializeFMUstate(state)
        source.fmu.freeFMUstate(state)
        state = target.fmu.deSerializeFMUstate(data)
        target.fmu.setFMUstate(state)
        target.fmu.freeFMUstate(state)
        return
    state = source.fmu.getFMUState()
    data = source.fmu.serializeFMUState(state)
    source.fmu.freeFMUState(state)
    state = target.fmu.deserializeFMUState(data)
    target.fmu.setFMUState(state)
    target.fmu.freeFMUState(state)


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_state_restored_in_a_fresh_instance_steps_past_the_savers_stop_time(opener, name):
    parameters, inputs, outputs = CASES[name]
    whole = opener(name, "whole")
    whole.start(0.0, parameters)
    whole.set(**inputs)
    expected = _run(whole, 0, 1000, outputs)             # to 300 s in one run

    saver = opener(name, "saver")
    _set_up(saver, 150.0, parameters)
    saver.set(**inputs)
    saver.fmu.exitInitializationMode()
    first = _run(saver, 0, 500, outputs)                 # to 150 s, its stop time
    assert status_of(saver.fmu.doStep, 500 * H, H) == fmi2Error

    fresh = opener(name, "fresh")                        # never set up: no stop time
    _moved_state(saver, fresh)
    second = _run(fresh, 500, 1000, outputs)             # accepted to 300 s
    assert np.array_equal(np.array(first + second), np.array(expected))


def test_a_restored_state_keeps_the_stop_time_of_the_instance_it_goes_to(opener):
    parameters, inputs, outputs = CASES["Idob"]
    saver = opener("Idob", "saver")
    saver.start(0.0, parameters)                         # no stop time
    saver.set(**inputs)
    _run(saver, 0, 100, outputs)                         # to 30 s
    target = opener("Idob", "target")
    _set_up(target, 60.0)
    target.fmu.exitInitializationMode()
    _moved_state(saver, target)
    _run(target, 100, 200, outputs)                      # 30 s to 60 s: within its stop time
    assert status_of(target.fmu.doStep, 200 * H, H) == fmi2Error
    assert any("after the stop time 60.0" in m for m in target.texts())
