"""Drive an FMU in the tests: the project's one FMU session, opened from an FMU file."""

from __future__ import annotations

from pathlib import Path

import fmpy
import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2OK)

from components.cosim.session import FmuSession


def status_of(call, *args):
    """Run an FMPy call; return its FMI status (FMPy raises above fmi2Warning)."""
    try:
        result = call(*args)
    except FMICallException as exc:
        return exc.status
    return fmi2OK if result is None else result


def make_callbacks(logger) -> fmi2CallbackFunctions:
    """FMI callbacks with a Python logger (FMI 2.0 requires the memory functions too)."""
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    return callbacks


class Opened(FmuSession):
    """An instantiated FMU (:class:`~components.cosim.session.FmuSession`) from its file."""

    def __init__(self, fmu_path: Path, unzipdir: Path, name: str = "toy", logging_on=False):
        super().__init__(unzipdir, read_model_description(str(fmu_path)), name, logging_on)

    def start(self, start_time: float = 0.0, parameters=None):
        """The session's start: set up, parameters, initialise."""
        super().start(start_time, None, parameters)


def fmpy_outputs(fmu_path: Path, unzipdir: Path, settings: dict, outputs, steps: int,
                 step: float) -> np.ndarray:
    """One FMU run through FMPy: start values ``settings``, then ``steps`` steps of ``step``.

    Returns rows of (k, t_k, outputs after step k), k = 1 .. steps: what the C
    test hosts print.
    """
    o = Opened(fmu_path, unzipdir, name="fmpy")
    try:
        o.start(0.0, settings)
        rows = []
        for k in range(steps):
            o.fmu.doStep(k * step, step)
            rows.append([k + 1, (k + 1) * step, *o.get(*outputs)])
        return np.array(rows)
    finally:
        o.close()


def check_state_round_trip(open_fmu, name: str, inputs_of_k, step: float, parameters=None,
                           outputs=None) -> None:
    """fmi2Get/SetFMUstate, serialize into a fresh instance, and reset: each replays bit for bit.

    ``open_fmu(name, instance)`` opens an :class:`Opened`; ``inputs_of_k(k)``
    gives the inputs (interface order) at point ``k``; ``outputs`` are the
    names read (every output by default).
    """
    from components.system import COMPONENTS
    itf = COMPONENTS[name]
    outputs = list(outputs or itf.output_names)
    o = open_fmu(name, "first")
    o.start(0.0, parameters)

    def advance(fmu_o, k_from, k_to):
        rows = []
        for k in range(k_from, k_to):
            fmu_o.set(**dict(zip(itf.input_names, inputs_of_k(k))))
            rows.append(fmu_o.get(*outputs))
            fmu_o.fmu.doStep(k * step, step)
        return rows

    first = advance(o, 0, 200)
    state = o.fmu.getFMUstate()
    original = advance(o, 200, 300)
    o.fmu.setFMUstate(state)
    assert advance(o, 200, 300) == original          # bit for bit
    data = o.fmu.serializeFMUstate(state)
    o.fmu.freeFMUstate(state)
    fresh = open_fmu(name, "fresh")
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(data))
    assert advance(fresh, 200, 300) == original
    o.fmu.reset()
    o.start(0.0, parameters)
    assert advance(o, 0, 200) == first
