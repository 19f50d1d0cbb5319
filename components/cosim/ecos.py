"""Run an SSP archive in ecos (``ecospy``) and record real signals (DESIGN section 8).

ecos loads ``SystemStructure.ssd`` (components, connectors, connections,
inline parameter bindings), makes one FMU instance per component and steps
with its fixed-step algorithm: every instance does ``fmi2DoStep`` over
``[t_k, t_k + H]`` in parallel, then each connection copies the source
output read after the step into the sink input: Jacobi, like
``master.simulate(..., mode="jacobi")``. H is the step passed here (ecos
ignores ``osp:FixedStepAlgorithm``; its only step annotation is a
per-component ``osp:StepSizeHint``). Bindings are grouped by ParameterSet
name and only the set named at initialisation is applied (none without a
name), so :data:`~components.cosim.ssp.PARAMETER_SET` is selected. ecos
ignores FMI statuses: a refused call (failed ``fmi2ExitInitializationMode``,
a call on an instance the FMU no longer knows) is logged at debug level and
the run goes on with the last values read, so compare values, not success.

Alignment: row 0 is read after initialisation, row k after k steps of one
H, labelled ``t_k = start_time + k*H`` (ecos's own clock sums H). A value
read after a step is the output at ``t_k`` *after* ecos has set the inputs
of ``t_k``: equal to the Jacobi master's row k for outputs without
feedthrough from connected inputs (``plant.y*``); a feedthrough output
(``idob*.u``, ``fuzzy*.u0``) already reflects the inputs of ``t_k``, which
the Jacobi master's row (read before the inputs are set) does not.
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from ..runtime.timing import number_of_steps
from ..results import structured
from ..runtime.errors import EcosError
from .isolated import run_isolated
from .ssp import PARAMETER_SET

__all__ = ["EcosError", "run_ssp"]


def _import_ecospy():
    """``ecospy``, after loading the tbb wheel's ``libtbb.so.12`` globally."""
    tbb = Path(sys.prefix) / "lib" / "libtbb.so.12"
    try:
        if tbb.is_file():
            ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
        import ecospy
    except (ImportError, OSError) as error:
        raise ImportError("running an SSP archive in ecos needs the 'ecospy' package "
                          "(pip install ecospy tbb; ecospy's libecosc.so links "
                          f"libtbb.so.12): {error}") from error
    return ecospy


def _run(ssp_path: str, step_size: float, stop_time: float, signals: list[str],
         start_time: float, parameter_set: str | None) -> np.ndarray:
    ecospy = _import_ecospy()
    ecospy.EcosLib.set_log_level("warn")
    steps = number_of_steps(start_time, stop_time, step_size)
    identifiers = [s.replace(".", "::", 1) for s in signals]
    data = np.zeros((steps + 1, len(signals) + 1))
    data[:, 0] = start_time + np.arange(steps + 1) * step_size
    try:
        sim = ecospy.EcosSimulation(step_size=step_size, ssp_path=str(ssp_path))
    except Exception as error:  # ecospy raises bare Exception with ecos' message
        raise EcosError(f"ecos cannot load {ssp_path}: {error}") from None
    try:
        if not sim.init(start_time, parameter_set):
            raise EcosError(f"ecos init failed: {ecospy.EcosLib.get_last_error()}")
        for k in range(steps + 1):
            if k:
                sim.step(1)
            for j, identifier in enumerate(identifiers):
                try:
                    data[k, j + 1] = sim.get_real(identifier)
                except Exception as error:  # noqa: BLE001 - ecospy's bare Exception
                    raise EcosError(f"cannot read {signals[j]} at t = {data[k, 0]}: "
                                    f"{error}") from None
        sim.terminate()
    finally:
        sim.free()
    return structured(data, signals)


def run_ssp(ssp_path: str | os.PathLike, step_size: float, stop_time: float,
            signals: Sequence[str], start_time: float = 0.0,
            parameter_set: str | None = PARAMETER_SET, isolated: bool = False,
            timeout: float = 300.0) -> np.ndarray:
    """Run ``ssp_path`` in ecos and record ``signals`` at every communication point.

    Parameters
    ----------
    ssp_path : path
        An SSP archive (e.g. written by :func:`components.cosim.ssp.write_ssp`).
    step_size, stop_time, start_time : float
        Communication step H and the interval (a whole number of steps).
    signals : sequence of str
        ``"instance.variable"`` Real variables (outputs, inputs or parameters).
    parameter_set : str or None
        ParameterSet name ecos applies at initialisation; None applies none.
    isolated : bool
        Run ecos in a fresh Python process, so that a crash of the engine or
        of an FMU raises :class:`EcosError` instead of killing the caller
        (and the unzipped archive, which ecos does not remove, is removed).
    timeout : float
        Seconds allowed to the isolated process.

    Returns
    -------
    ndarray
        Structured array, ``time`` first; row k is ``t_k = start_time + k*H``
        (see the module docstring for what ecos has done by then).

    Raises
    ------
    ImportError
        If ``ecospy`` (or its ``libtbb.so.12``) is missing.
    EcosError
        If ecos refuses the archive, a signal does not exist, or the isolated
        process fails or dies.
    """
    signals = list(signals)
    if not isolated:
        return _run(str(ssp_path), float(step_size), float(stop_time), signals,
                    float(start_time), parameter_set)
    # ecos leaves its unzipped archive in the temp folder: make that ours
    return run_isolated("components.cosim.ecos", "_run",
                        [str(ssp_path), float(step_size), float(stop_time), signals,
                         float(start_time), parameter_set], EcosError,
                        f"ecos run of {ssp_path}", timeout, own_temp=True)
