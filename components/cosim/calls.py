"""The per-step FMI calls of a co-simulation loop, bound once as ctypes calls.

FMPy declares ``argtypes`` on its raw functions (``fmu.dll.fmi2GetReal``), so
ctypes converts every argument on every call through ``from_param``: about
0.6 us of a 0.9 us call. The loop's arguments never change type: the
component pointer, the value-reference and value arrays and their length
are fixed for the run, and the doStep time and step size are two ``c_double``
cells updated once per step. So each call is bound once, with its arguments
already ctypes objects, to the same C function without ``argtypes``
(``fmi2Status f()``, ctypes then passes each object as its own C type).

The bound calls keep the interpreter lock (``ctypes.PYFUNCTYPE``). FMPy's
functions release it around every call and take it back afterwards, and
the bridge of a Python FMU takes it again inside the call: two hand-offs
of the lock per call, for a call that is microseconds of C in a loop that
has nothing else to run meanwhile (a Python FMU's bridge then finds the
lock held by its own thread, which ``PyGILState_Ensure`` allows). A call
then costs about 0.3 us. The C functions, their arguments and their order
are the same as through FMPy's functions; instantiation, initialisation
and freeing still go through FMPy.

An FMI 3.0 FMU's calls are bound the same way with FMI 3's arguments
(``fmi3GetFloat64`` and ``fmi3SetFloat64`` take ``nValues`` after the values;
``fmi3DoStep`` writes its four flags into :class:`StepCells`, which
:meth:`StepCells.stopped` reads).
"""

from __future__ import annotations

import ctypes
from functools import partial

from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

__all__ = ["StepCells", "value_call", "step_call", "value_arrays"]

#: ``fmi2Status f(...)``: the arguments are passed as the ctypes objects they are,
#: the interpreter lock is kept
_STATUS_FUNCTION = ctypes.PYFUNCTYPE(ctypes.c_int)


def _unconverted(function) -> ctypes._CFuncPtr:
    """The C function of an FMPy raw function, called without argument conversion."""
    return _STATUS_FUNCTION(ctypes.cast(function, ctypes.c_void_p).value)


def value_arrays(vrs) -> tuple:
    """``(value references, values)``: the ctypes arrays of one get or set call."""
    return (fmi2ValueReference * len(vrs))(*vrs), (fmi2Real * len(vrs))()


def value_call(function, component, vrs, values, fmi: int = 2) -> partial:
    """``fmi2GetReal`` or ``fmi2SetReal`` on these arrays, as a call without arguments.

    With ``fmi=3``, ``fmi3GetFloat64`` or ``fmi3SetFloat64`` (``nValues`` is the count).

    Parameters
    ----------
    function : ctypes function
        FMPy's raw function (``fmu.dll.fmi2GetReal``).
    component : int
        The instance (``fmu.component``).
    vrs : ctypes array
        The value references (:func:`value_arrays`).
    values : ctypes array or c_void_p
        As many values, read or filled at each call; a ``c_void_p`` cell
        points at them (its ``len`` is not taken: ``vrs`` gives the count).

    Returns
    -------
    callable
        ``call() -> fmi2Status`` (an int).
    """
    count = ctypes.c_size_t(len(vrs))
    return partial(_unconverted(function), ctypes.c_void_p(component), vrs, count, values,
                   *((count,) if fmi == 3 else ()))


class StepCells:
    """The ``currentCommunicationPoint`` and step size every bound doStep reads."""

    def __init__(self):
        self.time, self.size, self.flag = ctypes.c_double(), ctypes.c_double(), \
            ctypes.c_int(fmi2True)
        #: FMI 3: noSetFMUStatePriorToCurrentPoint, and what fmi3DoStep writes
        self.flag3 = ctypes.c_bool(True)
        self.event, self.terminate, self.early = ctypes.c_bool(), ctypes.c_bool(), \
            ctypes.c_bool()
        self.last = ctypes.c_double()

    def set(self, t: float, h: float) -> None:
        """The arguments of the next doStep calls."""
        self.time.value, self.size.value = t, h

    def stopped(self) -> str | None:
        """What the last fmi3DoStep asked for that this master cannot do, or None.

        Its ``eventHandlingNeeded`` (the master uses no Event Mode),
        ``terminateSimulation`` or ``earlyReturn`` (the step ended before the next
        communication point).
        """
        asked = [name for name, flag in (("eventHandlingNeeded", self.event),
                                         ("terminateSimulation", self.terminate),
                                         ("earlyReturn", self.early)) if flag.value]
        return ", ".join(asked) or None


def step_call(function, component, cells: StepCells, fmi: int = 2) -> partial:
    """``fmi2DoStep(component, cells.time, cells.size, fmi2True)`` as a call without arguments.

    With ``fmi=3``, ``fmi3DoStep`` with its flags written into ``cells``.
    """
    if fmi == 3:
        return partial(_unconverted(function), ctypes.c_void_p(component), cells.time,
                       cells.size, cells.flag3, ctypes.byref(cells.event),
                       ctypes.byref(cells.terminate), ctypes.byref(cells.early),
                       ctypes.byref(cells.last))
    return partial(_unconverted(function), ctypes.c_void_p(component), cells.time, cells.size,
                   cells.flag)
