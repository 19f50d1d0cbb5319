"""The main job: build the FMUs if missing, run every scenario, write results/REPORT.md.

    python -m scenarios.run_all [--out results] [--fmus fmus] [--workers 2]
                                [--samples 16] [--scheduler tcp://host:8786]
                                [--plant PLANT.toml [--gains JSON]]

The four paper scenarios run in parallel worker processes (each FMU instance
lives in its worker's interpreter); the alpha sweep and the Monte Carlo
study run on Dask (a local cluster, or the scheduler given).

With ``--plant`` the scenarios and the sweeps run on that plant file's process with the
settings derived for it (:mod:`scenarios.plant_setup`) into ``<out>/<plant>/``, whose
``REPORT.md`` (:mod:`scenarios.plant_report`) has no claims of the paper. The paper's
plant file gives the paper's run and report in ``<out>/grinding_circuit/``.
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.run_all")

import importlib
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from components.commands import Parser, Progress, quiet
from components.interrupts import stop_on_signals

from .api import DEFAULT_RESULTS, add_fmu_options, ensure_fmus, fmu_folder, run_scenario
from .plant_setup import PAPER_SETUP, PlantSetup, add_plant_options, plant_setup_of
from .plant_report import write_plant_report
from .paper import fuzzy_surfaces
from .paper.claims import verdicts
from .paper.report import headline, load_all, write_report
from .studies import alpha_sweep, monte_carlo

SCENARIOS = ("step_output_disturbance", "sinusoidal_input_disturbance", "setpoint_tracking",
             "measurement_noise")


def _run(name: str, out: Path, fmus: Path, stop_time,
         plant: PlantSetup = PAPER_SETUP) -> tuple[str, list[str]]:
    module = importlib.import_module(f"scenarios.paper.{name}")
    results = run_scenario(module.build(plant), out, fmus, stop_time=stop_time, verbose=False)
    return name, [f"{r.case.key}: " + ("ok" if not r.error else "failed: " +
                                       r.error.splitlines()[0]) for r in results]


def main(argv=None, prog: str = "python -m scenarios.run_all") -> int:
    parser = Parser(prog, __doc__.splitlines()[0],
                    f"{prog} --fmu-set native --samples 4   # the same job on the C FMUs")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS)
    add_fmu_options(parser, dask=True)
    parser.add_argument("--stop-time", type=float, default=None,
                        help="shorter runs for a quick look (the report then says so)")
    parser.add_argument("--only", nargs="+", choices=SCENARIOS, default=list(SCENARIOS))
    parser.add_argument("--samples", type=int, default=16, help="Monte Carlo plants")
    parser.add_argument("--no-sweeps", action="store_true",
                        help="skip the alpha sweep and the Monte Carlo study")
    add_plant_options(parser)
    args = parser.parse_args(argv)
    quiet(args.verbose)
    plant = plant_setup_of(parser, args)
    try:
        with stop_on_signals():
            return _main(args, plant)
    except KeyboardInterrupt as stop:
        print(f"run_all: {str(stop) or 'interrupted'}; completed results are kept in {args.out}",
              file=sys.stderr)
        return 130


def _main(args, plant: PlantSetup) -> int:
    args.fmus = ensure_fmus(fmu_folder(args.fmus, args.fmu_set))
    failed = False
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool, \
            Progress(len(args.only), "scenarios") as progress:
        jobs = [pool.submit(_run, name, args.out, args.fmus, args.stop_time, plant)
                for name in args.only]
        for job in as_completed(jobs):
            name, lines = job.result()
            progress.done(name)
            for line in lines:
                failed |= "failed" in line
                if "failed" in line:
                    print(f"{name}/{line}")
    if not plant.paper:
        if not args.no_sweeps:
            _sweeps(args, plant)
        report = write_plant_report(args.out, list(args.only), plant, str(args.plant))
        print(f"wrote {report}")
        for line in headline(load_all(args.out, list(args.only)), plant):
            print(line)
        return 1 if failed else 0
    if not args.no_sweeps:
        _sweeps(args, plant)
    fuzzy_surfaces.write_all(args.out)       # f(E, DE) of every fuzzy mode
    report = write_report(args.out, list(args.only))
    print(f"wrote {report}")
    metrics = load_all(args.out, list(args.only))
    for line in headline(metrics):
        print(line)
    errors = [(c.text, m) for c, m, holds in verdicts(metrics) if m.startswith("error:")]
    for text, measured in errors:
        print(f"claim {text!r}: {measured}", file=sys.stderr)
    return 1 if failed or errors else 0


def _sweeps(args, plant: PlantSetup) -> None:
    """The alpha sweep and the Monte Carlo study of ``plant`` (the outer loops and schemes
    that run on it, its spread) into ``args.out``."""
    outers = [o for o in alpha_sweep.OUTER_LOOPS if plant.runs(o)]
    sweep = alpha_sweep.run_sweep(args.out, args.fmus, workers=args.workers,
                                  scheduler=args.scheduler, outers=outers, setup=plant)
    for outer in outers:
        print(f"alpha_sweep {outer}: " + alpha_sweep.bound_line(sweep[outer]))
    schemes = tuple(s for s, c in monte_carlo.SCHEMES.items() if plant.runs(c.outer))
    study = monte_carlo.run_monte_carlo(args.samples, plant.spread, out=args.out,
                                        fmus=args.fmus, workers=args.workers,
                                        scheduler=args.scheduler, schemes=schemes, setup=plant)
    for scheme in study["schemes"]:
        print(f"monte_carlo: {scheme} {study[scheme]['stable']}/{study[scheme]['samples']} "
              f"stable")


if __name__ == "__main__":
    sys.exit(main())
