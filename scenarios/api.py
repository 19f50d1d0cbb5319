"""The shared scenario API: a paper experiment as cases of the loop, run and measured.

A :class:`Scenario` is a list of :class:`~scenarios.runner.Case` plus the
run length and what to measure. :func:`run_scenario` runs every case with
the one runner (:func:`scenarios.runner.run_case`) and writes
``results/<scenario>/``:

- ``<case>.csv`` and ``<case>.ssp`` (the run with its parameters bound);
- ``metrics.json``: a :class:`~scenarios.records.RunRecord` per case, the
  scenario's own metrics and any error, with ``null`` and a reason for a
  metric that is not finite;
- the scenario's PNG figures (:mod:`scenarios.plots`).

Every file is written atomically into a fresh folder that replaces the old
one only when the run is complete (or was interrupted, then marked so), so
a killed run leaves the previous results whole and never a folder that
mixes two runs. A failing case is recorded with its error and partial rows;
the other cases still run.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from components.atomic import write_text
from components.interrupts import raise_if_stopped, stop_on_signals
from components.cosim.description import FMU_SETS, fmu_folder
from components.results import read_csv
from components.runtime.errors import interrupt_behind
from components.system import loop_parameters
from components.tempdirs import make_temp, remove_folder

from .plant_fmu import add_plant_fmu_options, around_plant_fmu, plant_fmu_out
from .plant_setup import PAPER_SETUP, PlantSetup, add_plant_options, plant_setup_of
from .records import RunRecord
from .runner import Case, Experiment, run_case

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FMUS = ROOT / "fmus"
DEFAULT_RESULTS = ROOT / "results"

__all__ = ["Case", "Experiment", "Scenario", "CaseResult", "run_scenario", "scenario_main",
           "loop_parameters", "ensure_fmus", "fresh_folder", "publish", "FMU_SETS",
           "add_fmu_options",
           "fmu_folder"]


@dataclass
class Scenario:
    """A paper experiment: cases, how they are run and measured, what is plotted.

    Attributes
    ----------
    name, title : str
        Folder name under ``results/``, and what it reproduces.
    cases : list of Case
    setup : Experiment
        Run length, step, events and what is measured, shared by every case
        (:class:`~scenarios.runner.Experiment`; default 1500 s at H = 0.1 s).
    plot : callable
        ``plot(scenario, results, out_dir) -> list of Path``.
    extra_metrics : callable, optional
        ``extra(scenario, results) -> dict`` stored under ``"scenario_metrics"``.
    plant_fmu, fmu_names : str and four names, optional
        Recorded in ``metrics.json`` when the cases run around a plant FMU.
    plant : PlantSetup
        The plant the cases run on (``--plant``); recorded in ``metrics.json`` when it is
        not :data:`~scenarios.plant_setup.PAPER_SETUP`.
    """

    name: str
    title: str
    cases: list[Case]
    setup: Experiment = field(default_factory=lambda: Experiment(1500.0))
    plot: Callable | None = None
    extra_metrics: Callable | None = None
    #: the plant FMU every case runs around (:mod:`scenarios.plant_fmu`) and its names
    #: for u1 u2 y1 y2, if any
    plant_fmu: str | None = None
    fmu_names: tuple = ()
    #: the plant the cases run on and its schemes' settings (:mod:`scenarios.plant_setup`)
    plant: PlantSetup = PAPER_SETUP

    def experiment(self, stop_time: float | None = None, engine: str = "master") -> Experiment:
        """:attr:`setup` for one run (``stop_time`` shortens it, ``engine`` picks the engine)."""
        stop = self.setup.stop_time if stop_time is None else float(stop_time)
        return replace(self.setup, stop_time=stop, engine=engine)


@dataclass
class CaseResult:
    """A case with its rows, for the figures and the scenario's own metrics."""

    case: Case
    data: np.ndarray
    error: str | None = None


def add_fmu_options(parser, dask: bool = False) -> None:
    """``--fmus`` and ``--fmu-set`` on a command's parser (with ``dask``: ``--workers``,
    ``--scheduler``), as every job of the project names them."""
    parser.add_argument("--fmus", type=Path, default=DEFAULT_FMUS,
                        help="FMU folder (default fmus/, built when missing)")
    parser.add_argument("--fmu-set", choices=FMU_SETS, default="python",
                        help="the pythonfmu FMUs (default, the design card) or the native C ones")
    if dask:
        parser.add_argument("--workers", type=int, default=2, help="local Dask worker processes")
        parser.add_argument("--scheduler", default=None,
                            help="address of a running Dask scheduler (tcp://host:8786)")


def ensure_fmus(fmu_dir: Path = DEFAULT_FMUS) -> Path:
    """The FMU folder, checked: every model of its set is there (built into ``fmus/`` if not).

    ``fmu_dir`` is a Python set's folder or its ``native/`` subfolder (both
    sets are built together; each runs every scheme on its own). Only
    the default folder is built when FMUs are missing: another folder is most
    likely a typo, and ``FileNotFoundError`` says how to build it.
    """
    sys.path.insert(0, str(ROOT))
    try:
        import build_fmus
        from components.native.build import MODELS as NATIVE_MODELS
    finally:
        sys.path.remove(str(ROOT))
    fmu_dir = Path(fmu_dir)
    native = fmu_dir.name == "native"
    base = fmu_dir.parent if native else fmu_dir
    wanted = [fmu_dir / f"{n}.fmu" for n in (NATIVE_MODELS if native else build_fmus.MODELS)]
    missing = [path.name for path in wanted if not path.is_file()]
    if missing and base.resolve() != DEFAULT_FMUS.resolve():
        raise FileNotFoundError(
            f"no FMUs in {base} ({', '.join(missing)} missing): build them with "
            f"`idobfuzzy build --dest {base}`, or leave out --fmus to use {DEFAULT_FMUS}, "
            f"built when missing")
    if missing:
        build_fmus.build(base)
    return fmu_dir


def fresh_folder(out_dir: Path, name: str) -> Path:
    """A new, empty folder beside ``out_dir/name`` (stale ones of killed runs removed)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return make_temp(f".{name}.run-", out_dir)


def publish(folder: Path, out_dir: Path, name: str) -> Path:
    """Replace ``out_dir/name`` by the complete run in ``folder``."""
    target = Path(out_dir) / name
    old = None
    if target.exists():
        old = make_temp(f".{name}.old-", Path(out_dir))
        target.rename(old / name)
    folder.rename(target)
    if old is not None:
        remove_folder(old)
    return target


def _guarded(errors: dict, what: str, function, *args):
    try:
        return function(*args)
    except Exception as error:  # noqa: BLE001 - recorded; the results so far are kept
        stop = interrupt_behind(error)
        if stop is not None:       # an interrupt that a clean-up error replaced: stop
            raise stop from error
        errors[what] = f"{type(error).__name__}: {error}"
        return None


def _record_interrupted(records: dict, case: Case | None, folder: Path, why: str) -> None:
    """List the case the interrupt stopped if its CSV (partial or whole) was written.

    The interrupt may come during the run (the rows so far are written) or
    after its CSV and before its record: either way every CSV in the
    folder has its record, which says the case was interrupted.
    """
    if case is None:
        return
    path = folder / f"{case.key}.csv"
    if case.key in records or not path.exists():
        return
    records[case.key] = RunRecord(case.key, case.label, case.idob, f"interrupted: {why}",
                                  False, "interrupted", None, len(read_csv(path))).to_json()


def _finite_tree(value, where: str, reasons: dict):
    """``value`` (nested dicts and lists) with every non-finite number None, its path in ``reasons``."""
    if isinstance(value, dict):
        return {k: _finite_tree(v, f"{where}.{k}" if where else str(k), reasons)
                for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_tree(v, f"{where}[{i}]", reasons) for i, v in enumerate(value)]
    if isinstance(value, float) and not math.isfinite(value):
        reasons[where] = f"not finite ({value})"
        return None
    return value


def _summarise(scenario: Scenario, results: list, folder: Path,
               summary: dict) -> KeyboardInterrupt | None:
    """Add the scenario's own metrics and its figures (not after an interrupt) to ``summary``.

    An interrupt that comes here is returned, not raised, so that the cases
    run so far are still published (marked interrupted, without figures).
    """
    try:
        if scenario.extra_metrics is not None:
            extra = _guarded(summary["errors"], "scenario_metrics", scenario.extra_metrics,
                             scenario, results) or {}
            # a run cut short (--stop-time) can leave a metric without data: None, named
            summary["scenario_metrics"] = _finite_tree(extra, "", summary.setdefault(
                "not_finite", {}))
        if scenario.plot is not None and not summary["interrupted"]:
            figures = _guarded(summary["errors"], "figures", scenario.plot, scenario,
                               results, folder) or []
            summary["figures"] = [Path(p).name for p in figures]
    except KeyboardInterrupt as stop:
        summary["interrupted"] = summary["interrupted"] or str(stop) or "interrupted"
        return stop
    return None


def run_scenario(scenario: Scenario, out_dir: Path = DEFAULT_RESULTS,
                 fmu_dir: Path = DEFAULT_FMUS, engine: str = "master",
                 stop_time: float | None = None, verbose: bool = True,
                 progress=None) -> list[CaseResult]:
    """Run every case, write CSV, SSP, metrics.json and figures into ``out_dir/<name>``.

    ``progress`` (a :class:`components.commands.Progress`) hears of each
    finished case; otherwise ``verbose`` prints a failed case's first line.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C (or SIGTERM under :func:`scenario_main`), as
        :class:`~components.runtime.errors.SimulationInterrupted` when it
        came during a run: the completed cases are published first, with
        ``"interrupted"`` saying where it stopped.
    """
    experiment = scenario.experiment(stop_time, engine)
    if engine == "master":
        ensure_fmus(fmu_dir)
    folder = fresh_folder(out_dir, scenario.name)
    summary = {"scenario": scenario.name, "title": scenario.title, "engine": engine,
               "step_size": experiment.step_size, "stop_time": experiment.stop_time,
               "interrupted": False, "cases": {}, "errors": {},
               **({"plant_fmu": scenario.plant_fmu, "fmu_names": list(scenario.fmu_names)}
                  if scenario.plant_fmu else {}),
               **({"plant": scenario.plant.name, "plant_settings": list(scenario.plant.settings),
                   "not_run": dict(scenario.plant.not_run)}
                  if scenario.plant is not PAPER_SETUP else {})}
    results, current = [], None
    try:
        try:
            for case in scenario.cases:
                current = case
                record, data = run_case(case, experiment, folder, fmu_dir)
                summary["cases"][case.key] = record.to_json()
                results.append(CaseResult(case, data, record.error))
                if progress is not None:
                    progress.done(case.key)
                if verbose and record.error:
                    print(f"  {scenario.name}/{case.key}: failed: "
                          f"{record.error.splitlines()[0]}")
                raise_if_stopped()      # one lost after the case's last point
        except KeyboardInterrupt as stop:       # SimulationInterrupted included
            summary["interrupted"] = str(stop) or "interrupted"
            _record_interrupted(summary["cases"], current, folder, summary["interrupted"])
            raise
        finally:
            late_stop = _summarise(scenario, results, folder, summary)
            write_text(folder / "metrics.json", json.dumps(summary, indent=2, allow_nan=False))
            publish(folder, out_dir, scenario.name)
            if late_stop is not None:
                raise late_stop
    except BaseException:
        remove_folder(folder)    # only if it was not published
        raise
    return results


def scenario_main(build: Callable[..., Scenario], argv=None, prog: str | None = None) -> int:
    """Command line of one scenario script (``idobfuzzy scenario NAME``); ``build(plant)``
    builds it on a :class:`~scenarios.plant_setup.PlantSetup` (``build()``: the paper's)."""
    from components.commands import Parser, Progress, quiet
    scenario = build()
    prog = prog or f"python -m scenarios.paper.{scenario.name}"
    parser = Parser(prog, scenario.title, f"{prog} --fmu-set native --stop-time 300")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS, help="results folder")
    add_fmu_options(parser)
    parser.add_argument("--engine", choices=("master", "reference"), default="master")
    parser.add_argument("--stop-time", type=float, default=None,
                        help=f"shorter run (default {scenario.setup.stop_time} s)")
    add_plant_fmu_options(parser)
    add_plant_options(parser)
    args = parser.parse_args(argv)
    quiet(args.verbose)
    args.out = plant_fmu_out(parser, args)
    if args.plant is not None or args.gains is not None:
        scenario = build(plant_setup_of(parser, args))
    if args.plant_fmu is not None:
        if args.engine != "master":
            parser.error("--plant-fmu runs on the master only (the reference simulator "
                         "knows only our blocks)")
        scenario = replace(scenario, cases=around_plant_fmu(scenario.cases, args.plant_fmu,
                                                            args.fmu_names),
                           plant_fmu=str(args.plant_fmu), fmu_names=args.fmu_names)
    print(f"{scenario.name}: {scenario.title}")
    try:
        with stop_on_signals(), Progress(len(scenario.cases), scenario.name) as progress:
            results = run_scenario(scenario, args.out, fmu_folder(args.fmus, args.fmu_set),
                                   args.engine, args.stop_time, progress=progress)
    except KeyboardInterrupt as stop:
        print(f"{scenario.name}: {str(stop) or 'interrupted'}; the completed cases are in "
              f"{Path(args.out) / scenario.name}", file=sys.stderr)
        return 130
    return 1 if any(r.error for r in results) else 0

