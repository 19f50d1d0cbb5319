"""The one experiment runner: system -> SSP -> simulate -> CSV -> metrics -> stability.

Every run of the project goes through :func:`run_case`: the paper scenarios
(:mod:`scenarios.api`), the alpha sweep and the Monte Carlo study. A case is
data (:class:`Case`: key, label, loop parameters, topology), an experiment
is data (:class:`Experiment`: step, length, events, what is measured), so a
new outer loop only describes its system and cases.

Trust: the ``.ssp`` and the CSV are written atomically; any exception of the
run is recorded against the case with the rows before it (the CSV keeps
them); only an interrupt stops the caller, after the partial CSV is
written. One stability rule (:func:`classify_stability`) serves everyone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from components import metrics
from components.cosim.description import loop_system
from components.cosim.master import simulate as master_simulate
from components.cosim.ssp import LIBCOSIM_SERIAL, write_ssp
from components.cosim.ssp import Experiment as SspExperiment
from components.reference import simulate as reference_simulate
from components.results import structured, write_csv
from components.runtime.errors import (SimulationError, SimulationInterrupted,
                                       interrupt_behind)
from components.system import FUZZY_LOOP, Topology

from .records import OutputMetrics, RunRecord, finite_or_none

__all__ = ["Case", "Experiment", "run_case", "classify_stability", "case_metrics",
           "DIVERGENCE_FACTOR"]

#: a run has diverged once an output exceeds this many times the largest excitation
DIVERGENCE_FACTOR = 10.0
ENGINES = ("master", "reference")


@dataclass(frozen=True)
class Case:
    """One run of a loop: ``key`` (file stem), ``label`` (legend), the parameters.

    ``idob`` says whether the Idobs are enabled (estimation panels show only
    those); ``topology`` is the loop (:data:`components.system.FUZZY_LOOP`).
    """

    key: str
    label: str
    parameters: dict
    idob: bool = True
    topology: Topology = FUZZY_LOOP


@dataclass(frozen=True)
class Experiment:
    """How a case is run and measured.

    Attributes
    ----------
    stop_time, step_size, start_time : float
    events : dict
        output index (1, 2) -> time its disturbance or set point acts
        (peak and settling time are measured from there).
    input_disturbance : bool
        Also measure ``RMS(d_hat - d_in)`` after ``transient`` seconds.
    transient : float
    persistent : bool
        The excitation goes on to the end (sines, noise): stable means
        bounded; otherwise stable also means every output settles.
    record : sequence of str, optional
        Recorded signals (every output by default).
    engine : {"master", "reference"}
    """

    stop_time: float
    step_size: float = 0.1
    start_time: float = 0.0
    events: dict = field(default_factory=lambda: {1: 0.0, 2: 0.0})
    input_disturbance: bool = False
    transient: float = 300.0
    persistent: bool = False
    record: Sequence[str] | None = None
    engine: str = "master"


def case_metrics(data: np.ndarray, experiment: Experiment, reasons: dict) -> dict:
    """The :class:`OutputMetrics` of ``y1`` and ``y2``; non-finite values become None."""
    t = data["time"]
    out = {}
    for i in (1, 2):
        e = data[f"excitation.r{i}"] - data[f"plant.y{i}"]
        event = experiment.events[i]
        acted = len(t) > 0 and event < t[-1]     # a shortened run may end before the event

        def keep(name, value):
            return finite_or_none(value, f"y{i}.{name}", reasons)
        rms = None
        if experiment.input_disturbance and len(t) and t[-1] >= experiment.transient:
            rms = metrics.rms_after(t, data[f"idob{i}.d_hat"] - data[f"excitation.d_in{i}"],
                                    experiment.transient)
        out[f"y{i}"] = OutputMetrics(
            IAE=keep("IAE", metrics.iae(t, e)), ISE=keep("ISE", metrics.ise(t, e)),
            peak_deviation=keep("peak_deviation", metrics.peak_deviation(e[t >= event]))
            if acted else None,
            settling_time=keep("settling_time", metrics.settling_time(t, e, event))
            if acted else None,
            total_variation_u=keep("total_variation_u",
                                   metrics.total_variation(data[f"idob{i}.u"])),
            rms_d_hat_minus_d_in=keep("rms_d_hat_minus_d_in", rms))
    return out


def classify_stability(data: np.ndarray, experiment: Experiment,
                       error: str | None = None) -> tuple[bool, str]:
    """The one stability verdict of a run: ``(stable, reason)``.

    Unstable if the run failed, if an output is not finite or exceeds
    :data:`DIVERGENCE_FACTOR` times the largest excitation (set points and
    disturbances), or, for a non-persistent excitation, if an output's
    error ``r - y`` is still outside the 5 % band of its peak in the last
    5 % of the run (the error, not ``y``: after a set-point step ``y``
    settles at the set point).
    """
    if error is not None:
        return False, f"failed: {error.splitlines()[0]}"
    outputs = [data[f"plant.y{i}"] for i in (1, 2)]
    if not all(np.all(np.isfinite(y)) for y in outputs):
        return False, "diverged: an output is not finite"
    channels = [n for n in data.dtype.names if n.startswith("excitation.")
                and not n.startswith("excitation.n")]
    scale = max([float(np.max(np.abs(data[n]))) for n in channels] + [1e-3])
    peak = max(float(np.max(np.abs(y))) for y in outputs)
    if peak > DIVERGENCE_FACTOR * scale:
        return False, f"diverged: |y| reached {peak:.3g} > {DIVERGENCE_FACTOR:g} x {scale:.3g}"
    if not experiment.persistent:
        t = data["time"]
        for i, y in zip((1, 2), outputs):
            event = experiment.events[i]
            error = data[f"excitation.r{i}"] - y
            if event < t[-1] and metrics.settling_time(t, error, event) is None:
                return False, f"not settled: y{i} is still outside the 5 % band at the end"
    return True, "stable"


def _simulate(case: Case, experiment: Experiment, fmus: Path, folder: Path,
              traces: bool, reuse: bool) -> np.ndarray:
    if experiment.engine == "reference":
        return reference_simulate(case.parameters, experiment.step_size, experiment.stop_time,
                                  experiment.start_time, experiment.record, case.topology)
    system = loop_system(fmus, case.parameters, case.topology)
    if traces:
        write_ssp(folder / f"{case.key}.ssp", system,
                  SspExperiment(experiment.start_time, experiment.stop_time,
                                experiment.step_size, LIBCOSIM_SERIAL))
    return master_simulate(system, experiment.step_size, experiment.stop_time,
                           experiment.start_time, experiment.record, reuse=reuse)


def run_case(case: Case, experiment: Experiment, folder: Path, fmus: Path,
             traces: bool = True, reuse: bool = False) -> tuple:
    """Run one case into ``folder``: ``<key>.ssp`` (master), ``<key>.csv``, the metrics.

    ``traces`` False writes neither file (a study's sample: its record is what is
    kept); ``reuse`` takes the FMUs extracted once for the process
    (:mod:`components.cosim.extracted`). Neither changes a number.

    Returns
    -------
    (RunRecord, ndarray)
        The record and the recorded rows (partial if the run failed).

    Raises
    ------
    SimulationInterrupted
        On Ctrl-C (or SystemExit inside an FMU), after the rows so far are
        written to the CSV.
    KeyboardInterrupt
        When a failure came from a clean-up that Ctrl-C interrupted
        (:func:`~components.runtime.errors.interrupt_behind`), after the
        CSV is written: the interrupt stops the run, it is never recorded
        as the case's failure.
    ValueError
        For an unknown engine (before running).
    """
    if experiment.engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {experiment.engine!r}")
    folder = Path(folder)
    if traces:
        folder.mkdir(parents=True, exist_ok=True)
    error = None

    def keep(rows):
        if traces:
            write_csv(folder / f"{case.key}.csv", rows)
    try:
        data = _simulate(case, experiment, fmus, folder, traces, reuse)
    except SimulationInterrupted as stop:
        keep(stop.results)
        raise
    except Exception as failure:  # noqa: BLE001 - any failure is recorded against its case
        data = failure.results if isinstance(failure, SimulationError) else \
            structured(np.zeros((0, 1)), [])
        stop = interrupt_behind(failure)
        if stop is not None:       # an interrupt that a clean-up error replaced: stop
            keep(data)
            raise stop from failure
        error = str(failure) if isinstance(failure, SimulationError) else \
            f"{type(failure).__name__}: {failure}"
    keep(data)
    reasons: dict = {}
    record_metrics = None
    if error is None:
        try:
            record_metrics = case_metrics(data, experiment, reasons)
        except (KeyError, ValueError, ArithmeticError) as failure:
            error = f"metrics failed: {type(failure).__name__}: {failure}"
    stable, why = classify_stability(data, experiment, error) if len(data) or error \
        else (False, "no rows")
    record = RunRecord(case.key, case.label, case.idob, error, stable, why, record_metrics,
                       len(data), reasons)
    return record, data
