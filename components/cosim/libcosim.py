"""Run an SSP archive in libcosim (``libcosimpy``) and record real signals (DESIGN section 8).

libcosim loads ``SystemStructure.ssd`` with its own SSP parser (components,
connections, parameter bindings, the ``osp:FixedStepAlgorithm`` step
written by :func:`components.cosim.ssp.write_ssp`) and steps every instance
in parallel from a thread pool, then copies the outputs to the connected
inputs: Jacobi, like ``master.simulate(..., mode="jacobi")``.

Alignment: libcosim's observer holds the values after each step, so row k
(``k = 1 .. steps``) is read after k steps of one H and labelled
``t_k = start_time + k*H``; there is no row 0. Without signals the archive
simply runs to the stop time (what the benchmark times). :func:`run_fmu`
runs one FMU alone with initial values, the same way (the FMU tests).

libcosim reads FMI 1.0 and 2.0 FMUs only: an archive or FMU with an FMI 3.0 FMU
is refused before libcosim starts, with that reason (run it in the master or in
ecos; docs/engines.md).
"""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from ..results import structured
from ..runtime.errors import LibcosimError
from ..runtime.timing import number_of_steps
from .isolated import run_isolated
from .standards import fmi3_members

__all__ = ["LibcosimError", "run_ssp", "run_fmu", "refuse_fmi3"]


def _import_libcosim():
    """libcosimpy's execution, observer and logging modules (logging set to errors only)."""
    try:
        from libcosimpy import CosimExecution, CosimLogging, CosimObserver
    except ImportError as error:
        raise ImportError("running an SSP archive in libcosim needs the 'libcosimpy' "
                          f"package (pip install libcosimpy): {error}") from error
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.ERROR)
    return CosimExecution.CosimExecution, CosimObserver.CosimObserver


def refuse_fmi3(path) -> None:
    """Raise :class:`LibcosimError` if the ``.ssp`` or ``.fmu`` at ``path`` holds an FMI 3.0 FMU."""
    found = fmi3_members(path)
    if found:
        raise LibcosimError(
            f"libcosim cannot run {path}: it reads only FMI 1.0 and 2.0 FMUs, and "
            f"{', '.join(found)} {'is' if len(found) == 1 else 'are'} FMI 3.0; run this system "
            f"in the master (components.cosim.master) or in ecos, or take the FMI 2.0 FMUs")


def _run(ssp_path: str, step_size: float, stop_time: float, signals: list[str],
         start_time: float) -> np.ndarray:
    execution_type, observer_type = _import_libcosim()
    steps = number_of_steps(start_time, stop_time, step_size)
    try:
        execution = execution_type.from_ssp_file(str(ssp_path))
    except Exception as error:  # noqa: BLE001 - libcosimpy raises bare exceptions
        raise LibcosimError(f"libcosim cannot load {ssp_path}: {error}") from None
    data = np.zeros((steps, len(signals) + 1))
    data[:, 0] = start_time + np.arange(1, steps + 1) * step_size
    if not signals:
        if not execution.simulate_until(int(round(stop_time * 1e9))):
            raise LibcosimError(f"libcosim failed to simulate {ssp_path} to t = {stop_time}")
        return structured(data, signals)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    wanted = []
    for signal in signals:
        instance, _, variable = signal.partition(".")
        refs = [v.reference for v in execution.slave_variables(index.get(instance, -1))
                if v.name.decode() == variable] if instance in index else []
        if not refs:
            raise LibcosimError(f"libcosim: {ssp_path} has no variable {signal}")
        wanted.append((index[instance], refs[0]))
    observer = observer_type.create_last_value()
    execution.add_observer(observer)
    for k in range(steps):
        if not execution.step(1):
            raise LibcosimError(f"libcosim failed at step {k + 1} of {ssp_path}")
        data[k, 1:] = [observer.last_real_values(s, [r])[0] for s, r in wanted]
    return structured(data, signals)


def run_ssp(ssp_path: str | os.PathLike, step_size: float, stop_time: float,
            signals: Sequence[str] = (), start_time: float = 0.0, isolated: bool = False,
            timeout: float = 300.0) -> np.ndarray:
    """Run ``ssp_path`` in libcosim and record ``signals`` after every step.

    Parameters
    ----------
    ssp_path : path
        An SSP archive (e.g. written by :func:`components.cosim.ssp.write_ssp`);
        libcosim takes its step from the archive, which must be ``step_size``.
    step_size, stop_time, start_time : float
        Communication step H and the interval (a whole number of steps).
    signals : sequence of str
        ``"instance.variable"`` Real variables; none runs to the stop time.
    isolated : bool
        Run libcosim in a fresh Python process, so that a crash of the engine
        or of an FMU raises :class:`LibcosimError` instead of killing the caller.
    timeout : float
        Seconds allowed to the isolated process.

    Returns
    -------
    ndarray
        Structured array, ``time`` first; row k-1 holds the values after
        step k, at ``t_k = start_time + k*H``.

    Raises
    ------
    ImportError
        If ``libcosimpy`` is missing.
    LibcosimError
        If the archive holds an FMI 3.0 FMU (before libcosim starts), libcosim
        refuses the archive, a signal does not exist, a step
        fails, or the isolated process fails or dies.
    """
    refuse_fmi3(ssp_path)
    signals = list(signals)
    spec = [str(ssp_path), float(step_size), float(stop_time), signals, float(start_time)]
    if not isolated:
        return _run(*spec)
    return run_isolated("components.cosim.libcosim", "_run", spec, LibcosimError,
                        f"libcosim run of {ssp_path}", timeout)


def _run_fmu(fmu_path: str, values: dict, outputs: list[str], step_size: float,
             steps: int) -> np.ndarray:
    _import_libcosim()                    # logging to errors only, a clear ImportError
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    execution = CosimExecution.from_step_size(int(round(step_size * 1e9)))
    slave = execution.add_local_slave(CosimLocalSlave(fmu_path=fmu_path, instance_name="x"))
    refs = {v.name.decode(): (v.reference, CosimVariableType(v.type))
            for v in execution.slave_variables(slave)}
    missing = [n for n in list(values) + list(outputs) if n not in refs]
    if missing:
        raise LibcosimError(f"libcosim: {fmu_path} has no variable {missing[0]}")
    setters = {CosimVariableType.REAL: (execution.real_initial_value, float),
               CosimVariableType.INTEGER: (execution.integer_initial_value, int),
               CosimVariableType.BOOLEAN: (execution.boolean_initial_value, bool)}
    for name, value in values.items():
        ref, kind = refs[name]
        setter, convert = setters[kind]
        setter(slave, ref, convert(value))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    wanted = [refs[n][0] for n in outputs]
    rows = np.zeros((steps, len(outputs)))
    for k in range(steps):
        if not execution.step(1):
            raise LibcosimError(f"libcosim failed at step {k + 1} of {fmu_path}")
        rows[k] = observer.last_real_values(slave, wanted)
    return rows


def run_fmu(fmu_path: str | os.PathLike, values: dict, outputs: Sequence[str],
            step_size: float, steps: int, isolated: bool = True,
            timeout: float = 120.0) -> np.ndarray:
    """Run one FMU alone in libcosim: ``values`` as initial values, ``outputs`` after each step.

    Returns
    -------
    ndarray, shape (steps, len(outputs))
        Row k-1 holds the outputs after step k.

    Raises
    ------
    LibcosimError
        If the FMU is FMI 3.0, a name is no variable of the FMU, a step fails, or
        (``isolated``) the fresh process fails or dies.
    """
    refuse_fmi3(fmu_path)
    spec = [str(fmu_path), dict(values), list(outputs), float(step_size), int(steps)]
    if not isolated:
        return _run_fmu(*spec)
    return run_isolated("components.cosim.libcosim", "_run_fmu", spec, LibcosimError,
                        f"libcosim run of {fmu_path}", timeout)
