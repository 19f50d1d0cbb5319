"""The master's stepping kernel: the fixed-step loop in C over the FMUs' FMI functions.

:mod:`components.cosim.master` builds the plan of a run (the bound get, set
and doStep calls of :mod:`.calls`, in Gauss-Seidel or Jacobi order, and the
recorded columns); :func:`load` compiles ``kernel.c`` once (cached under
``build/kernel/`` by a hash of the source and the compiler) and
:class:`Kernel` runs points ``k_from .. k_to - 1`` of the plan in C, without
the interpreter lock, so a Python FMU's bridge takes it itself. The calls,
their order and the arrays are the Python loop's, so the results are the
same bits. The master runs the kernel in chunks, so Ctrl-C, the progress bar
and the parameter changes keep working between them. Without a C compiler
the master keeps its Python loop and says so once; so does a system with an
FMI 3.0 FMU (the kernel calls FMI 2.0's functions; :func:`python_loop_for_fmi3`).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["SOURCE", "load", "Kernel", "KernelStop", "python_loop_for_fmi3"]

SOURCE = Path(__file__).resolve().with_name("kernel.c")
CACHE = Path(__file__).resolve().parents[2] / "build" / "kernel"
_loaded: dict = {}


class _Call(ctypes.Structure):
    _fields_ = [("fn", ctypes.c_void_p), ("component", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p),
                ("first_source", ctypes.c_int), ("sources", ctypes.c_int)]


class _Source(ctypes.Structure):
    _fields_ = [("target", ctypes.c_int), ("array", ctypes.c_void_p), ("index", ctypes.c_int)]


class _StepCall(ctypes.Structure):
    _fields_ = [("fn", ctypes.c_void_p), ("component", ctypes.c_void_p)]


class _Plan(ctypes.Structure):
    _fields_ = [("calls", ctypes.c_int), ("call", ctypes.POINTER(_Call)),
                ("source", ctypes.POINTER(_Source)), ("steps", ctypes.c_int),
                ("step", ctypes.POINTER(_StepCall)), ("columns", ctypes.c_int),
                ("column_array", ctypes.POINTER(ctypes.c_void_p)),
                ("column_index", ctypes.POINTER(ctypes.c_int)),
                ("t_start", ctypes.c_double), ("h", ctypes.c_double)]


class _Stop(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int), ("k", ctypes.c_int), ("call", ctypes.c_int)]


class KernelStop(Exception):
    """A call of the plan returned a status above fmi2Warning at point ``k``."""

    def __init__(self, k: int, call: int, status: int):
        super().__init__(f"call {call} at point {k}: status {status}")
        self.k, self.call, self.status = k, call, status


def _compiler() -> list[str]:
    return shlex.split(os.environ.get("CC", "cc"))


def load() -> ctypes.CDLL | None:
    """The compiled kernel (compiled on first use); None if it cannot be built.

    The reason it cannot is printed once to stderr; the master then keeps its
    Python loop.
    """
    if "library" in _loaded:
        return _loaded["library"]
    library, problem = None, None
    try:
        version = subprocess.run([*_compiler(), "--version"], capture_output=True,
                                 text=True).stdout.splitlines()[:1]
        key = hashlib.sha256(SOURCE.read_bytes() + repr(version).encode()).hexdigest()[:16]
        path = CACHE / f"kernel-{key}.so"
        if not path.is_file():
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".kernel-", suffix=".so", dir=path.parent)
            os.close(fd)
            command = [*_compiler(), "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Werror",
                       str(SOURCE), "-o", tmp]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                os.unlink(tmp)
                raise RuntimeError(f"{shlex.join(command)}: {result.stderr.strip()}")
            os.replace(tmp, path)
        library = ctypes.CDLL(str(path))          # calls release the interpreter lock
        library.kernel_run.restype = ctypes.c_int
        library.kernel_run.argtypes = [ctypes.POINTER(_Plan), ctypes.c_int, ctypes.c_int,
                                       ctypes.c_void_p, ctypes.POINTER(_Stop)]
    except (OSError, RuntimeError) as error:
        problem = error
    if problem is not None:
        print(f"idobfuzzy: the master's C kernel is not available ({problem}); the runs take "
              f"the Python loop, same results, slower", file=sys.stderr)
    _loaded["library"] = library
    return library


def python_loop_for_fmi3(instances) -> None:
    """Say once per process that a system with FMI 3.0 ``instances`` takes the Python loop.

    The kernel makes FMI 2.0 calls; the Python loop makes the same calls of either
    standard in the same order, so the results are the same bits (tests/test_fmi3.py).
    """
    if "fmi3" not in _loaded:
        _loaded["fmi3"] = True
        print(f"idobfuzzy: the master's C kernel calls FMI 2.0 functions only; a system with "
              f"FMI 3.0 FMUs ({', '.join(instances)}) takes the Python loop, same calls, same "
              f"results", file=sys.stderr)


def _address(obj) -> int:
    return ctypes.cast(obj, ctypes.c_void_p).value


class Kernel:
    """One run's plan, packed for :func:`kernel_run`.

    Parameters
    ----------
    library : ctypes.CDLL
        :func:`load`'s.
    calls : list of (function, component, vrs, values, sources)
        The point's get and set calls in their order: the raw FMPy function,
        the component, the ctypes arrays of value references and values, and
        for a set the ``(target index, source array, source index)`` it copies
        first (:mod:`.calls`).
    steps : list of (function, component)
        The doSteps, in order.
    columns : list of (array, index)
        Where each recorded column after ``time`` is read.
    start_time, step_size : float
    """

    def __init__(self, library, calls, steps, columns, start_time: float, step_size: float):
        self.library = library
        sources = [s for *_, call_sources in calls for s in call_sources]
        self._sources = (_Source * max(1, len(sources)))(
            *[_Source(j, _address(array), index) for j, array, index in sources])
        packed, first = [], 0
        for fn, component, vrs, values, call_sources in calls:
            packed.append(_Call(_address(fn), component, _address(vrs), len(vrs),
                                _address(values), first, len(call_sources)))
            first += len(call_sources)
        self._calls = (_Call * max(1, len(packed)))(*packed)
        self._steps = (_StepCall * max(1, len(steps)))(
            *[_StepCall(_address(fn), component) for fn, component in steps])
        self._arrays = (ctypes.c_void_p * max(1, len(columns)))(
            *[_address(array) for array, _ in columns])
        self._indices = (ctypes.c_int * max(1, len(columns)))(*[i for _, i in columns])
        self.plan = _Plan(len(packed), self._calls, self._sources, len(steps), self._steps,
                          len(columns), self._arrays, self._indices, start_time, step_size)
        self._stop = _Stop()

    def run(self, k_from: int, k_to: int, rows: np.ndarray) -> None:
        """Points ``k_from .. k_to - 1`` into ``rows`` (C-contiguous float64, a row per point).

        Raises
        ------
        KernelStop
            With the point and the call that returned an error.
        """
        if self.library.kernel_run(ctypes.byref(self.plan), k_from, k_to,
                                   rows.ctypes.data, ctypes.byref(self._stop)):
            raise KernelStop(self._stop.k, self._stop.call, self._stop.status)
