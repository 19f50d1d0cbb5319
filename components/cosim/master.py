"""Fixed-step master algorithm on FMPy's ``FMU2Slave`` and ``FMU3Slave`` (DESIGN section 8).

Gauss-Seidel (default): at every communication point ``t_k = t_start + k*H``
outputs are read and inputs set in the topological order of the
feedthrough graph built from the modelDescriptions' output ``dependencies``
(a cycle is an algebraic loop and is refused by name), then every instance
steps over ``[t_k, t_k + H]``. Jacobi: every output is read before any input
is set, as parallel engines such as libcosim do, so a feedthrough output
reaches its readers one step late. Both initialise by propagating outputs
in dependency order in initialization mode.

The inner loop makes raw FMI calls on ctypes arrays built once, each bound
with its arguments (:mod:`.calls`); after the first point the C kernel
(:mod:`.kernel`) makes the same calls in stretches of points, without the
interpreter between them. An FMU error stops the run with
:class:`MasterError`, which names the instance, the time, the FMI call and
the FMU's log lines, and keeps the results so far.

FMI 2.0 and FMI 3.0 FMUs mix freely: each instance is called with its own
standard's functions (:class:`~.standards.Api`), the same calls in the same
order. A system with an FMI 3.0 FMU runs in the Python loop (the kernel makes
FMI 2.0 calls; it says so once), and stops with :class:`MasterError` if an
``fmi3DoStep`` asks for event handling, termination or an early return.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Warning

from ..commands import StepProgress
from ..plan import execute
from ..runtime.errors import MasterError, SimulationError
from ..runtime.timing import number_of_steps
from ..schedule import gauss_seidel_schedule
from ..tempdirs import make_temp, remove_folder
from .calls import StepCells, step_call, value_arrays, value_call
from .description import System
from .extracted import SHARED, extract_fmu
from .kernel import Kernel, KernelStop, load, python_loop_for_fmi3
from .session import FmuSession

__all__ = ["MasterError", "Master", "simulate"]

MODES = ("gauss-seidel", "jacobi")
#: prefix of the master's extraction folders in the system temp folder
TEMP_PREFIX = "idobfuzzy_master_"


def _inputs_of(md) -> list[str]:
    return [v.name for v in md.modelVariables if v.causality == "input"]


def _output_dependencies(md) -> dict[str, list[str]]:
    """output -> the inputs it depends on at the same instant (all if undeclared)."""
    inputs = _inputs_of(md)
    deps = {}
    for unknown in md.outputs:
        if unknown.dependencies is None:   # FMI: no attribute means every input
            deps[unknown.variable.name] = list(inputs)
        else:
            deps[unknown.variable.name] = [v.name for v in unknown.dependencies
                                           if v.causality == "input"]
    return deps


class Master:
    """Runs a :class:`System` of FMUs on FMPy.

    Parameters
    ----------
    system : System
        Instances, connections, parameters.
    mode : {"gauss-seidel", "jacobi"}
    logging_on : bool
        Ask the FMUs for debug logging.
    kernel : bool
        Run the points after the first in the C kernel (:mod:`.kernel`): the same
        calls in the same order, the same bits, without the interpreter between
        them; False (or no C compiler) keeps the Python loop.
    reuse : bool
        Take the FMUs extracted once for the process (:mod:`.extracted`; what
        the studies' workers do) instead of extracting them for this master.

    Raises
    ------
    AlgebraicLoopError
        In Gauss-Seidel mode, if the feedthrough graph has a cycle.
    ValueError
        For an unknown mode, variable or parameter.
    """

    def __init__(self, system: System, mode: str = "gauss-seidel", logging_on: bool = False,
                 kernel: bool = True, reuse: bool = False):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.system, self.mode, self.logging_on = system, mode, logging_on
        self.kernel, self.reuse = kernel, reuse
        self._tmp = None
        try:
            self._tmp = make_temp(TEMP_PREFIX)   # removed at exit if an interrupt beats close()
            self._load(system)
        except BaseException:
            self.close()
            raise

    def _load(self, system: System) -> None:
        self._unzipped: dict[Path, tuple[str, object]] = {}
        for path in system.components.values():
            path = Path(path).resolve()
            if path not in self._unzipped:
                self._unzipped[path] = SHARED.get(path) if self.reuse else \
                    extract_fmu(path, self._tmp / f"fmu{len(self._unzipped)}")
        self._descriptions = {name: self._unzipped[Path(p).resolve()][1]
                              for name, p in system.components.items()}
        names = list(system.components)
        for n, values in system.parameters.items():
            variables = {v.name: v for v in self._descriptions[n].modelVariables}
            for parameter in values:
                v = variables.get(parameter)
                if v is None or v.causality != "parameter":
                    raise ValueError(f"{n} has no parameter {parameter!r}")
        self._outputs = {n: _output_dependencies(self._descriptions[n]) for n in names}
        self._inputs = {n: _inputs_of(self._descriptions[n]) for n in names}
        # Gauss-Seidel order; also used to initialise in Jacobi mode, so a
        # loop is refused in both (an engine would need to iterate it)
        self.schedule = gauss_seidel_schedule(names, self._outputs, self._inputs,
                                              system.connections)

    # -- context manager -----------------------------------------------------
    def close(self) -> None:
        """Remove the extracted FMUs (wholly, even if Ctrl-C comes meanwhile)."""
        if self._tmp is not None:
            remove_folder(self._tmp)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- run -------------------------------------------------------------------
    def simulate(self, step_size: float, stop_time: float, start_time: float = 0.0,
                 record: Sequence[str] | None = None, progress: bool | None = None,
                 parameter_changes: Sequence[tuple[float, str, float]] = ()) -> np.ndarray:
        """Run once from fresh instances and record every communication point.

        Parameters
        ----------
        step_size, stop_time, start_time : float
            Communication step H and the interval.
        record : sequence of str, optional
            ``"instance.variable"`` outputs or inputs; every output by default.
        progress : bool, optional
            Progress bar on stderr; by default only on a terminal, for runs
            longer than two seconds.
        parameter_changes : sequence of (time, "instance.parameter", value)
            Tunable parameters to set at the first communication point at
            or after ``time`` (before that point's propagation).

        Returns
        -------
        ndarray
            Structured array, ``time`` first.

        Raises
        ------
        MasterError
            If an FMU call fails; ``results`` holds the points before it.
        """
        steps = number_of_steps(start_time, stop_time, step_size)
        names = list(self.system.components)
        instances = {n: FmuSession(self._unzipped[Path(p).resolve()][0], self._descriptions[n],
                                   n, self.logging_on, instantiate=False,
                                   pool=SHARED if self.reuse else None)
                     for n, p in self.system.components.items()}
        # every output of every instance is read into one ctypes array per
        # instance; every set action has its own array; all built once
        slot, reads, writes = {}, [], []
        for n in names:
            outs = list(self._outputs[n])
            vrs, values = value_arrays([instances[n].vr[o] for o in outs])
            reads.append((n, vrs, values))
            slot.update({f"{n}.{o}": (values, k) for k, o in enumerate(outs)})
        for action in self.schedule:
            if action.kind == "set":
                n = action.instance
                vrs, values = value_arrays([instances[n].vr[v] for v in action.variables])
                writes.append((n, vrs, values, tuple((k, *slot[src]) for k, src
                                                     in enumerate(action.sources))))
                slot.update({f"{n}.{v}": (values, k) for k, v in enumerate(action.variables)})
        record = list(record) if record is not None else [
            f"{n}.{o}" for n in names for o in self._outputs[n]]
        missing = [r for r in record if r not in slot]
        if missing:
            raise ValueError(f"cannot record {missing}: only outputs and connected inputs")
        record_slots = [slot[r] for r in record]
        for _, target, _ in parameter_changes:
            inst, _, parameter = target.partition(".")
            v = inst in instances and instances[inst].variables.get(parameter)
            if not v or v.causality != "parameter":
                raise ValueError(f"parameter change of unknown parameter {target!r}")
        where = {"instance": names[0], "call": "fmi2Instantiate"}
        # the calls of a communication point, filled once the instances exist:
        # (call, values, sources, instance, name) in Gauss-Seidel order, in
        # Jacobi order (every get first), and the doSteps
        propagation, jacobi, stepping = [], [], []
        cells = StepCells()
        bar = StepProgress(steps, progress)

        def initialise():
            for n in names:
                where["instance"] = n
                _initialise(instances[n], where, start_time, stop_time,
                            self.system.parameters.get(n, {}))
            dll = {n: instances[n].fmu.dll for n in names}
            component = {n: instances[n].component for n in names}
            api = {n: instances[n].api for n in names}
            get, put = ({n: getattr(dll[n], getattr(api[n], f)) for n in names}
                        for f in ("get_real", "set_real"))
            # (bound call, values, sources, instance, name, (raw function, vrs) for the kernel)
            gets = {n: (value_call(get[n], component[n], vrs, values, api[n].version), values,
                        (), n, api[n].get_real, (get[n], vrs))
                    for n, vrs, values in reads}
            sets = [(value_call(put[n], component[n], vrs, values, api[n].version), values,
                     sources, n, api[n].set_real, (put[n], vrs))
                    for n, vrs, values, sources in writes]
            in_order = iter(sets)
            propagation.extend(gets[a.instance] if a.kind == "get" else next(in_order)
                               for a in self.schedule)
            jacobi.extend([*gets.values(), *sets])
            stepping.extend((step_call(getattr(dll[n], api[n].do_step), component[n], cells,
                                       api[n].version), n, api[n]) for n in names)
            if library is not None:      # the same calls of every later point, in C
                kernel.append(Kernel(
                    library, [(raw, component[n], vrs, values, sources)
                              for _, values, sources, n, _, (raw, vrs) in later],
                    [(dll[n].fmi2DoStep, component[n]) for n in names], record_slots,
                    start_time, step_size))
            propagate(0, start_time)
            for n in names:
                where["instance"], where["call"] = n, instances[n].api.exit
                instances[n].fmu.exitInitializationMode()
            where["call"] = "propagation"

        # the plan of the points after the first, chosen once for the run
        later = propagation if self.mode == "gauss-seidel" else jacobi
        fmi3 = [n for n in names if instances[n].api.version == 3]
        if self.kernel and fmi3:
            python_loop_for_fmi3(fmi3)
        library, kernel = (load() if self.kernel and not fmi3 else None), []

        def propagate(k, t):
            # fill each set array from its sources, then call
            for call, values, sources, instance, name, _ in later if k else propagation:
                for j, array, index in sources:
                    values[j] = array[index]
                status = call()
                if status > fmi2Warning:
                    raise _CallFailed(instance, name, status)

        def read(row):
            row[1:] = [array[index] for array, index in record_slots]

        def advance(t, h):
            cells.set(t, h)
            for do_step, n, api in stepping:
                if do_step() > fmi2Warning:
                    raise _CallFailed(n, api.do_step)
                if api.version == 3 and cells.stopped():
                    raise _CallFailed(n, f"{api.do_step} (it set {cells.stopped()})")

        def chunk(k_from, k_to, data):
            try:
                kernel[0].run(k_from, k_to, data)
            except KernelStop as stop:
                calls = later if stop.call < len(later) else None
                failed = _CallFailed(calls[stop.call][3], calls[stop.call][4], stop.status) \
                    if calls else _CallFailed(names[stop.call - len(later)], "fmi2DoStep")
                failed.point = stop.k
                raise failed from None

        def apply_change(target, value):
            where["instance"], _, parameter = target.partition(".")
            where["call"] = f"set parameter {parameter}"
            instances[where["instance"]].set_one(parameter, value)

        def finish():
            for n in names:
                where["instance"], where["call"] = n, instances[n].api.terminate
                instances[n].fmu.terminate()

        def failure(error, t, partial):
            if isinstance(error, (FMICallException, _CallFailed)):
                if isinstance(error, _CallFailed):
                    where["instance"], where["call"] = error.instance, error.call
                inst = instances[where["instance"]]
                return MasterError(inst.name, where["call"], t, getattr(error, "status", None),
                                   inst.log, partial)
            return SimulationError(f"run failed at t = {t} in {where['instance']} "
                                   f"({where['call']}): {type(error).__name__}: {error}",
                                   partial)

        try:
            return execute(steps, start_time, step_size, record, propagate, read, advance,
                           initialise=initialise, finish=finish, changes=parameter_changes,
                           apply_change=apply_change, failure=failure, where=where,
                           progress=bar.update if bar.enabled else None,
                           chunk=chunk if library is not None else None)
        finally:
            bar.close()
            for inst in instances.values():
                inst.close()


class _CallFailed(Exception):
    """A raw FMI call of the inner loop returned a status above fmi2Warning (``point``:
    where the kernel's stretch stopped)."""

    def __init__(self, instance: str, call: str, status: int | None = None):
        super().__init__(f"{instance}: {call}")
        self.instance, self.call, self.status, self.point = instance, call, status, None


def _initialise(inst: FmuSession, where: dict, start_time: float, stop_time: float,
                parameters: dict) -> None:
    """Instantiate, set up, apply the parameters, enter initialization mode."""
    where["call"] = inst.api.instantiate
    inst.instantiate()
    inst.start(start_time, stop_time, parameters, exit_initialization=False, where=where)


def simulate(system: System, step_size: float, stop_time: float, start_time: float = 0.0,
             record: Sequence[str] | None = None, mode: str = "gauss-seidel",
             progress: bool | None = None, parameter_changes=(),
             kernel: bool = True, reuse: bool = False) -> np.ndarray:
    """Run ``system`` once with a :class:`Master` and return the results."""
    with Master(system, mode, kernel=kernel, reuse=reuse) as master:
        return master.simulate(step_size, stop_time, start_time, record, progress,
                               parameter_changes)
