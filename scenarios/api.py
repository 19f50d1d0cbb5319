"""The shared scenario API: cases of the closed loop, run, saved, measured.

A :class:`Scenario` is a list of :class:`Case` (a labelled set of loop
parameters) plus the run length and what to measure. :func:`run_scenario`
runs every case with the FMPy master (Gauss-Seidel) on the FMUs, or with
the reference simulator, and writes ``results/<scenario>/``:

- ``<case>.csv``: every recorded signal at every communication point;
- ``<case>.ssp``: the same run as an SSP archive with its parameters
  bound, for any other engine;
- ``metrics.json``: per case and output IAE, ISE, peak deviation,
  settling time, total variation of u and, for input disturbances, the
  RMS of ``d_hat - d_in`` after the transient;
- the scenario's PNG figures (:mod:`scenarios.plots`).

A failing case is recorded with its error and partial results; the others
still run.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from components import metrics
from components.cosim.description import loop_system
from components.cosim.master import simulate as master_simulate
from components.results import write_csv
from components.cosim.ssp import Experiment, write_ssp
from components.reference import SimulationError
from components.reference import simulate as reference_simulate
from components.system import loop_parameters

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FMUS = ROOT / "fmus"
DEFAULT_RESULTS = ROOT / "results"

__all__ = ["Case", "Scenario", "CaseResult", "run_scenario", "scenario_main",
           "loop_parameters", "ensure_fmus"]


@dataclass(frozen=True)
class Case:
    """One run of the loop.

    Attributes
    ----------
    key : str
        File stem of its CSV and SSP (``idob_fuzzy_alpha15``).
    label : str
        Legend text (``IDOB-FUZZY, alpha = 15``).
    parameters : dict
        instance -> parameter values (see :func:`loop_parameters`).
    idob : bool
        Whether the Idobs are enabled (estimation panels show only these).
    """

    key: str
    label: str
    parameters: dict
    idob: bool = True


@dataclass
class Scenario:
    """A paper experiment: cases, run length, what is measured and plotted.

    Attributes
    ----------
    name : str
        Folder name under ``results/``.
    title : str
        What it reproduces (``Fig. 4: step output disturbances``).
    cases : list of Case
    stop_time, step_size : float
    events : dict
        output index (1, 2) -> time its disturbance or set point acts
        (settling time is measured from there).
    input_disturbance : bool
        Measure ``RMS(d_hat - d_in)`` after ``transient`` seconds.
    transient : float
    plot : callable
        ``plot(scenario, results, out_dir) -> list of Path``.
    extra_metrics : callable, optional
        ``extra(scenario, results) -> dict`` stored under ``"scenario"``.
    """

    name: str
    title: str
    cases: list[Case]
    stop_time: float = 1500.0
    step_size: float = 0.1
    events: dict = field(default_factory=lambda: {1: 0.0, 2: 0.0})
    input_disturbance: bool = False
    transient: float = 300.0
    plot: Callable | None = None
    extra_metrics: Callable | None = None


@dataclass
class CaseResult:
    case: Case
    data: np.ndarray
    error: str | None = None


def ensure_fmus(fmu_dir: Path = DEFAULT_FMUS) -> Path:
    """Build the FMUs with ``build_fmus.py`` unless all four are there."""
    names = ("GrindingCircuit", "Idob", "FuzzyPrefilter", "Excitation")
    if all((fmu_dir / f"{n}.fmu").is_file() for n in names):
        return fmu_dir
    sys.path.insert(0, str(ROOT))
    try:
        import build_fmus
    finally:
        sys.path.remove(str(ROOT))
    build_fmus.build(fmu_dir)
    return fmu_dir


def case_metrics(scenario: Scenario, data: np.ndarray) -> dict:
    """The metrics of one run, per output."""
    t = data["time"]
    out = {}
    for i in (1, 2):
        e = data[f"excitation.r{i}"] - data[f"plant.y{i}"]
        event = scenario.events[i]
        acted = event < t[-1]   # a shortened run may end before the event
        entry = {
            "IAE": metrics.iae(t, e),
            "ISE": metrics.ise(t, e),
            "peak_deviation": metrics.peak_deviation(e[t >= event]) if acted else None,
            "settling_time": metrics.settling_time(t, e, event) if acted else None,
            "total_variation_u": metrics.total_variation(data[f"idob{i}.u"]),
        }
        if scenario.input_disturbance:
            entry["rms_d_hat_minus_d_in"] = metrics.rms_after(
                t, data[f"idob{i}.d_hat"] - data[f"excitation.d_in{i}"], scenario.transient)
        out[f"y{i}"] = entry
    return out


def run_scenario(scenario: Scenario, out_dir: Path = DEFAULT_RESULTS,
                 fmu_dir: Path = DEFAULT_FMUS, engine: str = "master",
                 stop_time: float | None = None, verbose: bool = True) -> list[CaseResult]:
    """Run every case, write CSV, SSP, metrics.json and figures.

    Parameters
    ----------
    engine : {"master", "reference"}
        The FMPy master on the FMUs, or the reference simulator (no FMI).
    stop_time : float, optional
        Shorter runs (quick checks); the scenario's own by default.
    """
    if engine not in ("master", "reference"):
        raise ValueError(f"engine must be 'master' or 'reference', got {engine!r}")
    stop = scenario.stop_time if stop_time is None else float(stop_time)
    folder = Path(out_dir) / scenario.name
    folder.mkdir(parents=True, exist_ok=True)
    if engine == "master":
        ensure_fmus(fmu_dir)
    results, summary = [], {"scenario": scenario.name, "title": scenario.title,
                            "engine": engine, "step_size": scenario.step_size,
                            "stop_time": stop, "cases": {}}
    for case in scenario.cases:
        error = None
        try:
            if engine == "master":
                system = loop_system(fmu_dir, case.parameters)
                write_ssp(folder / f"{case.key}.ssp", system,
                          Experiment(0.0, stop, scenario.step_size))
                data = master_simulate(system, scenario.step_size, stop)
            else:
                data = reference_simulate(case.parameters, scenario.step_size, stop)
        except SimulationError as failure:
            data, error = failure.results, str(failure)
        write_csv(folder / f"{case.key}.csv", data)
        entry = {"label": case.label, "idob": case.idob, "error": error}
        if error is None:
            entry["metrics"] = case_metrics(scenario, data)
        summary["cases"][case.key] = entry
        results.append(CaseResult(case, data, error))
        if verbose:
            status = "failed: " + error.splitlines()[0] if error else "ok"
            print(f"  {scenario.name}/{case.key}: {status}")
    if scenario.extra_metrics is not None:
        summary["scenario_metrics"] = scenario.extra_metrics(scenario, results)
    if scenario.plot is not None:
        summary["figures"] = [p.name for p in scenario.plot(scenario, results, folder)]
    (folder / "metrics.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    return results


def scenario_main(build: Callable[[], Scenario], argv=None) -> int:
    """Command line of one scenario script."""
    scenario = build()
    parser = argparse.ArgumentParser(description=scenario.title)
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS, help="results folder")
    parser.add_argument("--fmus", type=Path, default=DEFAULT_FMUS, help="FMU folder")
    parser.add_argument("--engine", choices=("master", "reference"), default="master")
    parser.add_argument("--stop-time", type=float, default=None,
                        help=f"shorter run (default {scenario.stop_time} s)")
    args = parser.parse_args(argv)
    print(f"{scenario.name}: {scenario.title}")
    results = run_scenario(scenario, args.out, args.fmus, args.engine, args.stop_time)
    return 1 if any(r.error for r in results) else 0
