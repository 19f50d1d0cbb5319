"""The WrappedPlant FMU when the plant FMU inside it fails (components/native/wrapper.c).

tests/faulty_plant/ is a first-order plant FMU that fails on purpose (the environment
variable FAULTY_PLANT picks the faults): a refused step is put back to the same bytes of
state; a plant that fails fatally or cannot put its state back makes every later call a
refusal that says why; a plant state that cannot be serialized refuses the wrapper's.
The loop around a working plant FMU from elsewhere: tests/test_foreign_loop.py.
"""

from __future__ import annotations

import pytest
from fmpy.fmi1 import FMICallException

from fmi_helpers import Opened

FAULTY_NAMES = ("v1", "v2", "y1", "y2")


def _wrapped_session(faulty_fmu, tmp_path, monkeypatch, faults: str):
    from fmpy import extract

    from components.native.wrapper import wrapped_plant_fmu
    monkeypatch.setenv("FAULTY_PLANT", faults)          # read when the plant is instantiated
    wrapped = wrapped_plant_fmu(faulty_fmu, FAULTY_NAMES)
    o = Opened(wrapped, extract(str(wrapped), str(tmp_path / "w")), "wrapped")
    o.start(0.0)
    o.set(u1=1.0, u2=-1.0)
    for k in range(3):
        o.fmu.doStep(0.1 * k, 0.1)
    return o


def test_a_refused_step_is_put_back(faulty_fmu, tmp_path, monkeypatch):
    """The plant refuses its fourth step after changing its state: the wrapper's whole state
    (the plant's inside) is the same bytes after the refusal as before it."""
    o = _wrapped_session(faulty_fmu, tmp_path, monkeypatch, "refuse")
    try:
        before, state = o.get("y1", "y2"), bytes(o.fmu.serializeFMUstate(o.fmu.getFMUstate()))
        with pytest.raises(FMICallException):
            o.fmu.doStep(0.3, 0.1)
        assert any("WrappedPlant: the step to t = 0.4 is refused: the plant FMU FaultyPlant: "
                   "fmi2DoStep returned status 3: a refused step, on purpose" in t
                   for t in o.texts()), o.texts()
        assert o.get("y1", "y2") == before and before[0] > 0.2
        assert bytes(o.fmu.serializeFMUstate(o.fmu.getFMUstate())) == state
    finally:
        o.close()


@pytest.mark.parametrize("faults, message", [
    ("refuse,norestore", "putting its state back failed"),
    ("fatal", "returned status 4: a fatal fault, on purpose"),
])
def test_a_plant_that_cannot_go_on_refuses_every_later_call(faulty_fmu, tmp_path, monkeypatch,
                                                            faults, message):
    o = _wrapped_session(faulty_fmu, tmp_path, monkeypatch, faults)
    try:
        with pytest.raises(FMICallException):
            o.fmu.doStep(0.3, 0.1)
        assert any(message in t for t in o.texts()), o.texts()
        with pytest.raises(FMICallException):
            o.fmu.doStep(0.3, 0.1)
        assert any("the plant FMU takes no further call" in t and message in t
                   for t in o.texts()), o.texts()
    finally:
        o.close()                            # and freeing it is still allowed


def test_a_state_the_plant_cannot_serialize_is_refused(faulty_fmu, tmp_path, monkeypatch):
    o = _wrapped_session(faulty_fmu, tmp_path, monkeypatch, "noserialize")
    try:
        with pytest.raises(FMICallException):
            o.fmu.getFMUstate()
        assert any("the FMU state could not be written" in t for t in o.texts())
        o.fmu.doStep(0.3, 0.1)               # the run goes on
    finally:
        o.close()
