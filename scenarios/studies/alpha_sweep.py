"""The alpha trade-off: sweep alpha (both loops), co-simulate each, draw the predicted bound.

Grid ``alpha = 1.25^k`` s. Each point runs the real plant (H = 0.1 s, 2000 s)
under step output disturbances on both outputs at t = 50 s, twice: with a
small amplitude (0.001, where the fuzzy PI's linearisation about the origin
holds) and with the Fig. 4 amplitude (0.1). A run is unstable if it fails,
or if an output is still outside a 5 % band of its peak in the last 5 % of
the run (it diverges or does not settle); with ``--plant-fmu PLANT.fmu`` every point runs
around that FMU instead (:mod:`scenarios.plant_fmu`; ``metrics.json`` then adds
``plant_fmu``, ``fmu_names`` and ``predicted_for``). Outer loops (``--outer``, one or
more; all points go to Dask in one batch, :mod:`scenarios.parallel`):

- ``fuzzy`` (default): IDOB-FUZZY, the project's fuzzy gains, on the whole
  grid ``k = 3 .. 18`` (1.95 s ... 55.5 s); predicted bound
  :func:`components.analysis.sampled_loop.predicted_alpha_min`;
- ``mpc``: IDOB-MPC (:data:`components.system.MPC_LOOP`, the default DMC),
  predicted bound :func:`components.analysis.mpc_loop.predicted_alpha_min`
  (exact: the unconstrained MPC is linear);
- ``fuzzy_span2``: IDOB-FUZZY with ``output_span = 2`` (min-max inference)
  and :data:`components.runtime.fuzzy_pi.SPAN2_GAINS`, predicted with the
  same LoopModel settings.

``mpc`` and ``fuzzy_span2`` run only a window of the grid around their
prediction (:data:`WINDOWS`: from 4 grid steps below to 4 above the grid
point at or below it, nine points), to keep ``run_all`` within its budget;
their large-signal boundaries (measured) lie inside it too.

``metrics.json``: ``grid_ratio, step_size, stop_time, small_amplitude,
large_amplitude`` and, per outer loop run (key ``fuzzy``, ``mpc``,
``fuzzy_span2``), ``predicted_alpha_min``, ``simulated_alpha_min`` (the
smallest grid alpha from which every small-signal run is stable),
``simulated_alpha_min_large_signal``, ``runs`` and ``figure`` (one PNG per
outer loop: IAE, settling time and total variation of u against alpha with
the predicted bound). Case keys carry the outer loop (``alpha_...`` for
fuzzy, ``mpc_alpha_...``, ``fuzzy_span2_alpha_...``); every run leaves its
CSV and ``.ssp``.

On the process of a plant file (``--plant PLANT.toml [--gains JSON]``,
:mod:`scenarios.plant_setup`) each point runs that plant with its own settings, only the
outer loops that run on it are swept, each on :data:`PLANT_WINDOW` around the coupled
bound the design analysis predicts for that plant (``predicted_for`` says so), and the
sweep goes to ``<out>/<plant>/alpha_sweep/``.

    python -m scenarios.studies.alpha_sweep [--outer fuzzy mpc fuzzy_span2] [--workers 2 |
                                     --scheduler tcp://host:8786] --out /tmp/sweep
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.studies.alpha_sweep")

import json
import math
from pathlib import Path

from components.analysis import mpc_loop
from components.analysis.sampled_loop import predicted_alpha_min
from components.atomic import atomic_path, write_text
from components.commands import Parser, quiet
from components.runtime import fuzzy_pi
from components.tempdirs import remove_folder

from ..api import (DEFAULT_FMUS, DEFAULT_RESULTS, add_fmu_options, ensure_fmus, fmu_folder,
                  fresh_folder, publish)
from ..parallel import run_case_task, run_tasks
from ..plant_fmu import ROLES, add_plant_fmu_options, around_plant_fmu, plant_fmu_out
from ..plant_setup import PAPER_SETUP, PlantSetup, add_plant_options, plant_setup_of
from ..runner import Case, Experiment
from ..schemes import SCHEMES
from .sweep_figure import plot

NAME = "alpha_sweep"
RATIO = 1.25
GRID_EXPONENTS = range(3, 19)          # 1.95 s ... 55.5 s
STEP, STOP, EVENT = 0.1, 2000.0, 50.0
SMALL, LARGE = 0.001, 0.1
#: the outer loops the sweep can run, in the order of the metrics and the figures
OUTER_LOOPS = tuple(SCHEMES)
#: outer loop -> (grid steps below, above) the grid point at or below its prediction;
#: None: the whole grid GRID_EXPONENTS
WINDOWS = {"fuzzy": None, "mpc": (4, 4), "fuzzy_span2": (4, 4)}
#: every outer loop's window on a plant file's process (the paper's grid is the paper's)
PLANT_WINDOW = (4, 4)


def grid(exponents=GRID_EXPONENTS) -> list[float]:
    return [RATIO ** k for k in exponents]


def _checked_outer(outer: str) -> str:
    if outer not in OUTER_LOOPS:
        raise ValueError(f"outer loop must be one of {OUTER_LOOPS}, got {outer!r}")
    return outer


def case(alpha: float, amplitude: float, outer: str = "fuzzy",
         setup: PlantSetup = PAPER_SETUP) -> Case:
    """The sweep point: ``outer`` at ``alpha`` (both loops), steps of ``amplitude`` at EVENT.

    The loop's parameters are those of the scheme of the same name
    (:data:`scenarios.schemes.SCHEMES`) on ``setup``'s plant, as in the paper scenarios.
    """
    excitation = {"d_out1_step_amplitude": amplitude, "d_out1_step_time": EVENT,
                  "d_out2_step_amplitude": amplitude, "d_out2_step_time": EVENT}
    scheme = SCHEMES[_checked_outer(outer)]
    prefix = "" if outer == "fuzzy" else f"{outer}_"
    return Case(f"{prefix}alpha_{alpha:.4g}_amplitude_{amplitude:g}",
                f"{SCHEMES[outer].label}, alpha = {alpha:.4g} s, steps of {amplitude:g}",
                scheme.parameters(alpha=(alpha, alpha), excitation=excitation,
                                  **setup.loop_kwargs(outer)),
                topology=scheme.topology)


def predicted_bound(outer: str = "fuzzy", setup: PlantSetup = PAPER_SETUP) -> float:
    """The analysis' alpha_min (both loops) for ``outer`` at H = STEP: on a plant file's
    process the coupled bound on the diagonal its setup holds
    (:attr:`~scenarios.plant_setup.PlantSetup.bounds`)."""
    if outer in setup.bounds:
        return setup.bounds[outer]
    if _checked_outer(outer) == "mpc":
        return mpc_loop.predicted_alpha_min(STEP)
    if outer == "fuzzy_span2":
        return predicted_alpha_min(STEP, gains=fuzzy_pi.SPAN2_GAINS, output_span=2)
    return predicted_alpha_min(STEP)


def predicted_bound_task(item: dict) -> dict:
    """:func:`predicted_bound` of ``item["outer"]`` on a worker (single-threaded BLAS there)."""
    return {"outer": item["outer"], "predicted": predicted_bound(item["outer"])}


def window(predicted: float, below: int, above: int) -> list[float]:
    """Grid points from ``below`` steps under the one at or below ``predicted`` to ``above`` over."""
    centre = math.floor(math.log(predicted) / math.log(RATIO))
    return grid(range(centre - below, centre + above + 1))


def experiment(stop: float = STOP) -> Experiment:
    """Every sweep point: H = STEP, events at EVENT, stable = bounded and settled."""
    return Experiment(stop, STEP, events={1: EVENT, 2: EVENT})


def summarise_point(alpha: float, amplitude: float, record: dict) -> dict:
    """The sweep's view of one run record (sums over both loops)."""
    out = {"alpha": alpha, "amplitude": amplitude, "key": record.get("key"),
           "error": record.get("error"), "stable": bool(record.get("stable")),
           "stability": record.get("stability")}
    m = record.get("metrics")
    if m:
        settle = [m[y]["settling_time"] for y in ("y1", "y2")]
        parts = {"IAE": [m[y]["IAE"] for y in ("y1", "y2")],
                 "total_variation_u": [m[y]["total_variation_u"] for y in ("y1", "y2")]}
        out.update({k: None if None in v else sum(v) for k, v in parts.items()})
        out["settling_time"] = None if None in settle else max(settle)
        peaks = [m[y]["peak_deviation"] for y in ("y1", "y2")]
        out["peak"] = None if None in peaks else max(peaks)
    return out


#: the columns of ``runs.csv``, the sweep's one table (a row per run)
TABLE = ("outer", "key", "alpha", "amplitude", "stable", "stability", "IAE",
         "total_variation_u", "settling_time", "peak", "error")


def write_table(path: Path, summary: dict, outers) -> Path:
    """Every run of every outer loop of ``summary`` as a row of ``runs.csv``."""
    import csv
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(TABLE)
        for o in outers:
            for run in summary[o]["runs"]:
                writer.writerow([o] + [run.get(c) if run.get(c) is not None else ""
                                       for c in TABLE[1:]])
    return path


def boundary(runs: list[dict]) -> float | None:
    """Smallest grid alpha from which every run is stable (None if the largest is not)."""
    ordered = sorted(runs, key=lambda r: r["alpha"])
    best = None
    for run in reversed(ordered):
        if not run["stable"]:
            break
        best = run["alpha"]
    return best


def _alphas_of(outer: str, alphas, predicted: float, windows: dict) -> list[float]:
    if isinstance(alphas, dict):
        alphas = alphas.get(outer)
    if alphas is not None:
        return list(alphas)
    return grid() if windows[outer] is None else window(predicted, *windows[outer])


def run_sweep(out: Path = DEFAULT_RESULTS, fmus: Path = DEFAULT_FMUS, alphas=None,
              amplitudes=(SMALL, LARGE), workers: int = 2, scheduler: str | None = None,
              stop: float = STOP, progress: bool | None = None,
              outers=OUTER_LOOPS, traces: bool = False, reuse: bool = True,
              windows: dict | None = None, plant_fmu=None, fmu_names=ROLES,
              setup: PlantSetup = PAPER_SETUP) -> dict:
    """Run the sweep of each outer loop in ``outers`` and write ``results/alpha_sweep/``.

    Parameters
    ----------
    alphas : sequence or mapping, optional
        The grid of every outer loop, or outer -> grid; by default the whole
        grid for ``fuzzy`` and the :data:`WINDOWS` around the prediction.
    windows : mapping, optional
        Outer loop -> ``(below, above)`` grid steps around its prediction
        (:func:`window`) or None for the whole grid, in place of :data:`WINDOWS`
        for the loops it names (where ``alphas`` gives no grid).
    outers : sequence of str
        Keys of :data:`OUTER_LOOPS` (default all: what ``run_all`` runs; the
        command line's default is ``fuzzy`` alone); all their points run in one
        Dask batch, after their predictions (one small batch: the windows need them).

    traces : bool
        Also keep every run's CSV and ``.ssp`` (each worker extracts the FMUs
        once, ``reuse``, and keeps only each run's metrics otherwise).
    plant_fmu, fmu_names : path and four names, optional
        Run every point around this plant FMU (:mod:`scenarios.plant_fmu`); the
        predicted bounds stay those of the paper's plant matrices (the analysis does not
        know the FMU's equations), and ``metrics.json`` says so.
    setup : PlantSetup
        The plant the points run on (module docstring); an outer loop that does not run
        on it is refused (``ValueError``, with the reason).

    Returns the metrics dict (the module docstring's schema). The runs go to a
    fresh folder that replaces the old one when complete.
    """
    outers = list(dict.fromkeys(_checked_outer(o) for o in outers))
    if not outers:
        raise ValueError("give at least one outer loop")
    setup.check_runs(outers)
    ensure_fmus(fmus)
    # on the workers: the eigenvalue problems are ~10x slower with threaded BLAS on a busy machine
    computed = [o for o in outers if o not in setup.bounds]
    bounds = run_tasks(predicted_bound_task, [{"outer": o} for o in computed], workers,
                       scheduler, False, label="predicted bounds") if computed else []
    failed = [b for b in bounds if "predicted" not in b]
    if failed:
        raise ValueError(f"the predicted bound failed: {failed[0].get('error')}")
    predicted = {**{o: setup.bounds[o] for o in outers if o in setup.bounds},
                 **{b["outer"]: b["predicted"] for b in bounds}}
    windows = {**WINDOWS, **({o: PLANT_WINDOW for o in outers} if setup.bounds else {}),
               **(windows or {})}
    grids = {o: _alphas_of(o, alphas, predicted[o], windows) for o in outers}
    folder = fresh_folder(out, NAME)
    try:
        points = [(o, a, amp) for o in outers for amp in amplitudes for a in grids[o]]
        cases = [case(a, amp, o, setup) for o, a, amp in points]
        if plant_fmu is not None:
            cases = around_plant_fmu(cases, plant_fmu, fmu_names)
        items = [{"case": c, "experiment": experiment(stop), "folder": str(folder),
                  "fmus": str(Path(fmus).resolve()), "traces": traces, "reuse": reuse}
                 for c in cases]
        records = run_tasks(run_case_task, items, workers, scheduler, progress,
                            label="alpha sweep")
        summary = {"grid_ratio": RATIO, "step_size": STEP, "stop_time": stop,
                   "small_amplitude": SMALL, "large_amplitude": LARGE}
        if plant_fmu is not None:
            summary.update(plant_fmu=str(plant_fmu), fmu_names=list(fmu_names),
                           predicted_for="the paper's plant matrices, not the plant FMU")
        if setup is not PAPER_SETUP:
            summary.update(plant=setup.name, predicted_for=f"the matrices of {setup.name}")
        shown = ("real plant" if setup.paper else setup.title) if plant_fmu is None else \
            f"plant FMU {Path(plant_fmu).stem}"
        for o in outers:
            runs = [summarise_point(a, amp, r) for (oo, a, amp), r in zip(points, records)
                    if oo == o]
            small = [r for r in runs if r["amplitude"] == SMALL]
            large = [r for r in runs if r["amplitude"] == LARGE]
            summary[o] = {"predicted_alpha_min": predicted[o],
                          "simulated_alpha_min": boundary(small) if small else None,
                          "simulated_alpha_min_large_signal": boundary(large) if large else None,
                          "runs": runs,
                          "figure": plot(runs, predicted[o], folder, o, shown, (SMALL, LARGE),
                                         NAME).name}
        write_table(folder / "runs.csv", summary, outers)
        write_text(folder / "metrics.json", json.dumps(summary, indent=2, allow_nan=False))
        publish(folder, out, NAME)
    finally:
        remove_folder(folder)   # only if it was not published
    return summary


def bound_line(part: dict) -> str:
    """The predicted and simulated bounds of one outer loop's sweep, as printed."""
    def shown(value):
        return "none in the grid" if value is None else f"{value:.3g} s"
    return (f"predicted alpha_min {part['predicted_alpha_min']:.3g} s, simulated "
            f"{shown(part['simulated_alpha_min'])} (small steps), "
            f"{shown(part['simulated_alpha_min_large_signal'])} (steps of {LARGE:g})")


def main(argv=None, prog: str = "python -m scenarios.studies.alpha_sweep") -> int:
    parser = Parser(prog, "alpha sweep against the predicted bound",
                    f"{prog} --outer fuzzy mpc --span 2 --fmu-set native")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS)
    add_fmu_options(parser, dask=True)
    parser.add_argument("--outer", nargs="+", choices=OUTER_LOOPS, default=["fuzzy"],
                        help="outer loops to sweep (default: fuzzy)")
    parser.add_argument("--span", type=int, default=None,
                        help="only this many grid steps either side of each prediction")
    parser.add_argument("--small-only", action="store_true",
                        help="skip the large-signal (0.1) runs")
    parser.add_argument("--keep-traces", action="store_true",
                        help="also keep every run's CSV and .ssp (under alpha_sweep/)")
    add_plant_fmu_options(parser)
    add_plant_options(parser)
    args = parser.parse_args(argv)
    quiet(args.verbose)
    args.out = plant_fmu_out(parser, args)
    setup = plant_setup_of(parser, args)
    try:
        setup.check_runs(args.outer)
    except ValueError as error:
        parser.error(f"--outer {error}")
    alphas = None
    if args.span is not None:
        alphas = {o: window(predicted_bound(o, setup), args.span - 1, args.span)
                  for o in args.outer}
    amplitudes = (SMALL,) if args.small_only else (SMALL, LARGE)
    summary = run_sweep(args.out, fmu_folder(args.fmus, args.fmu_set), alphas, amplitudes,
                        args.workers, args.scheduler, outers=args.outer,
                        traces=args.keep_traces, plant_fmu=args.plant_fmu,
                        fmu_names=args.fmu_names, setup=setup)
    for o in args.outer:
        print(f"{o}: {bound_line(summary[o])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
