"""How the benchmark cases time their runs (see :mod:`scenarios.bench.benchmark`).

:func:`interleaved` takes the compared runs in turns, :func:`median_time`
repeats one run, and :func:`call_loop` times the FMI calls of one FMU
instance, made as the master makes them (:mod:`components.cosim.calls`).
Both take ``warmup`` uncounted rounds first: one in the benchmark, none in
its smoke (``--smoke``), which runs every case once and, timing nothing it
compares, without the pause and the garbage collection before each run.
"""

from __future__ import annotations

import gc
import statistics
import time
from pathlib import Path

__all__ = ["interleaved", "median_time", "call_loop", "extracted"]


def interleaved(runs: dict, repeat: int, self_timed: bool = False, warmup: int = 1,
                settle: bool | None = None) -> dict:
    """Median wall time of each ``runs[label]()``, the runs taking turns.

    ``warmup`` uncounted rounds first; then ``repeat`` rounds in which every run goes
    once, so that a slow spell of the machine hits all of them alike. Before
    each run the garbage of the previous one is collected and its threads
    (libcosim's pool) get a moment to finish.

    Parameters
    ----------
    runs : dict
        Label -> callable.
    repeat : int
        Counted rounds.
    self_timed : bool
        Each run returns the seconds to count (its own timed part) instead
        of being timed whole.
    warmup : int
        Uncounted rounds first (the benchmark: one; its smoke: none).
    settle : bool, optional
        Collect the garbage and pause before each run; by default if ``warmup``
        (the smoke's single round is no measurement: its runs follow each other).

    Returns
    -------
    dict
        Label -> (median, every counted time).
    """
    times = {label: [] for label in runs}
    settle = warmup > 0 if settle is None else settle
    for round_ in range(warmup + repeat):
        for label, run in runs.items():
            if settle:          # the previous run's garbage and threads settle first
                gc.collect()
                time.sleep(0.2)
            start = time.perf_counter()
            result = run()
            elapsed = result if self_timed else time.perf_counter() - start
            if round_ >= warmup:
                times[label].append(elapsed)
    return {label: (statistics.median(t), t) for label, t in times.items()}


def median_time(run, repeat: int, warmup: int = 1) -> tuple[float, list[float]]:
    """Median wall time of ``run()`` over ``repeat`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        run()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def call_loop(unzipdir: str, model_description, interface, table: list,
              parameters: dict | None = None) -> float:
    """Seconds of ``len(table)`` steps of set inputs, get outputs, doStep on one instance.

    Parameters
    ----------
    unzipdir : str
        The extracted FMU.
    model_description : fmpy ModelDescription
    interface : Interface
        The block's table (inputs and outputs in order).
    table : list of list of float
        The inputs of each step.
    parameters : dict, optional
        Parameter values set before the start (the defaults otherwise).

    Returns
    -------
    float
        The loop's time only (instantiation and initialisation excluded).
    """
    import ctypes

    from fmpy.fmi2 import fmi2Real

    from components.cosim.calls import StepCells, step_call, value_arrays, value_call
    from components.cosim.session import FmuSession
    vr = {v.name: v.valueReference for v in model_description.modelVariables}
    n_in = len(interface.inputs)
    # every step's inputs in one array; the set call reads them through a pointer
    # moved one row a step (no copy, like the master's arrays filled in place)
    rows = (fmi2Real * max(1, n_in * len(table)))(*[v for row in table for v in row])
    row_at = ctypes.c_void_p(ctypes.addressof(rows))
    session = FmuSession(unzipdir, model_description, interface.name)
    try:
        session.start(0.0, None, parameters)
        dll, component = session.fmu.dll, session.component
        in_vrs, _ = value_arrays([vr[p.name] for p in interface.inputs])
        out_vrs, out_values = value_arrays([vr[p.name] for p in interface.outputs])
        set_inputs = value_call(dll.fmi2SetReal, component, in_vrs, row_at) if n_in else None
        get_outputs = value_call(dll.fmi2GetReal, component, out_vrs, out_values)
        cells = StepCells()
        cells.set(0.0, 0.1)
        do_step = step_call(dll.fmi2DoStep, component, cells)
        first, stride = ctypes.addressof(rows), n_in * ctypes.sizeof(fmi2Real)
        start = time.perf_counter()
        for k in range(len(table)):
            if set_inputs is not None:
                row_at.value = first + k * stride
                set_inputs()
            get_outputs()
            cells.time.value = k * 0.1
            if do_step() > 1:
                raise RuntimeError(f"{interface.name}: fmi2DoStep failed at step {k}")
        elapsed = time.perf_counter() - start
        session.fmu.terminate()
        return elapsed
    finally:
        session.close()


def extracted(path: Path, folder: Path) -> tuple:
    """``(unzipdir, model description)`` of the FMU at ``path``, extracted into ``folder``."""
    from fmpy import extract, read_model_description
    return extract(str(path), unzipdir=str(folder)), read_model_description(str(path))
