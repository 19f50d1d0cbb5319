"""Monte Carlo robustness: N real plants around the nominal one, IDOB-FUZZY vs FUZZY, on Dask.

Sample ``i`` scales each of the 20 plant parameters of the *nominal* model (three per
element in coefficient form, :mod:`components.spread`) by a factor uniform in ``[1 - p, 1 + p]`` drawn from
``numpy.random.default_rng([seed, i])``, so a sample is the same whatever
the number of workers or the order they finish in. Each sample runs the
Fig. 6 case (sinusoidal input disturbances) under four schemes (:data:`SCHEMES`):
IDOB-FUZZY (Idobs designed on the nominal model, default alpha and gains),
FUZZY, IDOB-MPC (the MPC's model is the nominal one, the Idobs at the alpha
the analysis recommends for that loop) and MPC. A run is
unstable if it fails or if an output exceeds 1.0 (ten times the disturbance
amplitude; stable runs stay below 0.2). A failing FMU or a dead worker is
recorded against its sample with the reason; the other samples finish.

Writes ``results/monte_carlo/``: ``samples.csv`` (one row per sample and
scheme), ``metrics.json`` (fractions of stable runs, IAE distributions) and
``monte_carlo_iae.png`` (histograms).

On the process of a plant file (``--plant PLANT.toml [--gains JSON]``,
:mod:`scenarios.plant_setup`) each sample scales that file's nominal parameters, by its
``[monte_carlo]`` spread unless ``--spread`` is given (an element in coefficient form has
three: its gain, its time scale and its delay, :mod:`components.spread`); the Idobs,
the MPC's model and the alphas are the plant's own, only the schemes that run on it run,
and the study goes to ``<out>/<plant>/monte_carlo/``.

With a plant FMU from elsewhere (``--plant-fmu PLANT.fmu --fmu-names U1 U2 Y1 Y2``,
:func:`components.system.foreign_plant_loop`) the plant is that FMU, which has no
parameters of ours: each sample scales the parameters of the *nominal model the Idobs
use* instead (their g11 and g22; the MPC keeps the paper's model). So only the schemes
with the Idobs run (the baselines would repeat one run), and the command line puts the
study in ``<out>/<the FMU's name>/monte_carlo/``.

    python -m scenarios.studies.monte_carlo [--samples 16] [--spread 0.1] [--seed 1]
                                    [--workers 2 | --scheduler tcp://host:8786]
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.studies.monte_carlo")

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from components.atomic import atomic_path, write_text
from components.commands import Parser, quiet
from components.gains import recorded_model
from components.runtime.plant import ELEMENTS, FIELDS, NOMINAL
from components.spread import perturbed
from components.tempdirs import remove_folder

from ..api import (DEFAULT_FMUS, DEFAULT_RESULTS, add_fmu_options, ensure_fmus, fmu_folder,
                  fresh_folder, publish)
from ..parallel import run_case_task, run_tasks
from ..plant_fmu import ROLES, add_plant_fmu_options, plant_fmu_out
from ..plant_setup import PAPER_SETUP, PlantSetup, add_plant_options, plant_setup_of
from ..runner import Case, Experiment
from ..schemes import SCHEMES as OUTER_LOOPS
from ..paper.sinusoidal_input_disturbance import EXCITATION

NAME = "monte_carlo"


@dataclass(frozen=True)
class McScheme:
    """A scheme of the study: an outer loop, with the Idobs (at the setup's recommended
    alpha of that loop, :attr:`~scenarios.plant_setup.PlantSetup.recommended`) or without."""

    outer: str
    idob: bool
    label: str


#: scheme key -> what it runs (the keys are the columns of samples.csv)
SCHEMES = {
    "idob_fuzzy": McScheme("fuzzy", True, "IDOB-FUZZY"),
    "fuzzy": McScheme("fuzzy", False, "FUZZY"),
    "idob_mpc": McScheme("mpc", True, "IDOB-MPC"),
    "mpc": McScheme("mpc", False, "MPC"),
}


def draw_plant(seed: int, index: int, spread: float, nominal=NOMINAL) -> dict:
    """Sample ``index``: every parameter of ``nominal`` (default the paper's nominal model)
    times U[1 - spread, 1 + spread] (:func:`components.spread.perturbed`: an element in
    coefficient form scales its gain, its time scale and its delay)."""
    rng = np.random.default_rng([int(seed), int(index)])
    factors = rng.uniform(1.0 - spread, 1.0 + spread, size=(len(ELEMENTS), len(FIELDS)))
    return {name: perturbed(nominal[name], factors[e]) for e, name in enumerate(ELEMENTS)}


def case(index: int, plant: dict, scheme: str, invalid: bool = False,
         foreign: dict | None = None, setup: PlantSetup = PAPER_SETUP) -> Case:
    """Scheme ``scheme`` on the drawn ``plant`` in the Fig. 6 case.

    ``foreign`` (``outer loop key -> Topology``, :func:`foreign_loops`): the loop runs
    around that plant FMU, and the drawn elements are the Idobs' nominal model instead.
    ``setup``: the process the samples are drawn around, whose settings the loop takes.
    """
    chosen = SCHEMES[scheme]
    outer = OUTER_LOOPS[chosen.outer]
    alpha = setup.recommended[chosen.outer]
    drawn = {"plant_elements": plant} if foreign is None else {"nominal": plant}
    parameters = outer.parameters(alpha=(alpha, alpha), idob_enabled=chosen.idob,
                                  excitation=EXCITATION,
                                  **{**setup.loop_kwargs(chosen.outer), **drawn})
    if invalid:
        parameters["idob1"]["alpha"] = -1.0   # an invalid design: the FMU refuses it
    return Case(f"sample_{index}_{scheme}", f"{chosen.label}, sample {index}", parameters,
                idob=chosen.idob,
                topology=outer.topology if foreign is None else foreign[chosen.outer])


def foreign_loops(plant_fmu, names) -> dict:
    """The loops of the study around a plant FMU.

    Parameters
    ----------
    plant_fmu : path
        The plant FMU.
    names : (str, str, str, str)
        Its variables for u1 u2 y1 y2.

    Returns
    -------
    dict
        Outer loop key -> :func:`~components.system.foreign_plant_loop` of its topology.
    """
    from components.system import foreign_plant_loop
    return {key: foreign_plant_loop(OUTER_LOOPS[key].topology, plant_fmu, names)
            for key in {s.outer for s in SCHEMES.values()}}


def experiment(stop: float = 1500.0) -> Experiment:
    """Fig. 6 (persistent sines): stable means bounded (|y| <= 10 x the amplitude)."""
    return Experiment(stop, 0.1, events={1: 0.0, 2: 0.0}, persistent=True)


def _scheme_result(record: dict) -> dict:
    m = record.get("metrics")
    out = {"stable": bool(record.get("stable")), "stability": record.get("stability"),
           "error": record.get("error")}
    if m:
        out.update({"peak": max(m[y]["peak_deviation"] for y in ("y1", "y2")),
                    "IAE_y1": m["y1"]["IAE"], "IAE_y2": m["y2"]["IAE"]})
    return out


def summarise(samples: list[dict], schemes=tuple(SCHEMES)) -> dict:
    """Fractions of stable runs and IAE distributions of each scheme in ``schemes``."""
    summary = {"schemes": list(schemes)}
    for scheme in schemes:
        runs = [s.get(scheme) for s in samples]
        ran = [r for r in runs if r is not None and r.get("error") is None]
        stable = [r for r in ran if r["stable"]]
        entry = {"samples": len(samples), "completed": len(ran), "stable": len(stable),
                 "fraction_stable": len(stable) / len(samples) if samples else 0.0}
        for output in ("IAE_y1", "IAE_y2"):
            values = np.array([r[output] for r in stable])
            entry[output] = ({"median": float(np.median(values)),
                              "p10": float(np.percentile(values, 10)),
                              "p90": float(np.percentile(values, 90)),
                              "min": float(values.min()), "max": float(values.max())}
                             if values.size else None)
        summary[scheme] = entry
    summary["failed_samples"] = {s["index"]: s["error"] for s in samples if s.get("error")}
    return summary


def _write_csv(path: Path, samples: list[dict], schemes) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["sample", "scheme", "stable", "IAE_y1", "IAE_y2", "peak", "error"])
        for s in sorted(samples, key=lambda s: s["index"]):
            for scheme in schemes:
                r = s.get(scheme) or {"stable": False, "error": s.get("error")}
                writer.writerow([s["index"], scheme, r.get("stable"), r.get("IAE_y1"),
                                 r.get("IAE_y2"), r.get("peak"), r.get("error") or ""])


def plot(samples: list[dict], folder: Path, drawn: str = "plants") -> Path:
    from ..plots import pyplot
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    fig.suptitle(f"Monte Carlo, Fig. 6 case, {len(samples)} {drawn}: IAE of the stable runs")
    for ax, output in zip(axes, ("IAE_y1", "IAE_y2")):
        for scheme, chosen in SCHEMES.items():
            values = [s[scheme][output] for s in samples
                      if s.get(scheme) and s[scheme].get("stable")]
            if values:
                ax.hist(values, bins=12, alpha=0.5, label=f"{chosen.label} ({len(values)} stable)")
        ax.set_xlabel(f"IAE of {output[-2:]}")
        ax.set_ylabel(f"number of {drawn}")
        ax.legend(fontsize=8)
    # fixed margins: what tight_layout finds for these panels, without its extra draw
    fig.subplots_adjust(left=0.07, right=0.985, top=0.89, bottom=0.13, wspace=0.22)
    path = folder / f"{NAME}_iae.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def run_monte_carlo(samples: int = 16, spread: float = 0.1, seed: int = 1,
                    out: Path = DEFAULT_RESULTS, fmus: Path = DEFAULT_FMUS, workers: int = 2,
                    scheduler: str | None = None, stop: float = 1500.0,
                    invalid_samples=(), progress: bool | None = None,
                    schemes=tuple(SCHEMES), traces: bool = False, reuse: bool = True,
                    plant_fmu=None, fmu_names=ROLES, setup: PlantSetup = PAPER_SETUP) -> dict:
    """Run the study and write ``results/monte_carlo/``; returns the summary.

    Every (sample, scheme) is one :func:`scenarios.runner.run_case` on Dask;
    the runs go to a fresh folder that replaces the old one when complete.
    ``schemes`` (keys of :data:`SCHEMES`, default all) chooses what runs.
    Each worker extracts the FMUs once (``reuse``) and keeps only each run's
    metrics; ``traces`` also keeps its CSV and ``.ssp`` under ``runs/``.
    The results are the same whatever the workers, the reuse or the order.
    ``plant_fmu`` (with its ``fmu_names`` for u1 u2 y1 y2): the loops run around that
    plant FMU and the samples perturb the Idobs' nominal model (module docstring).
    ``setup``: the samples are drawn around its nominal model (:func:`draw_plant`), and
    only schemes that run on it are allowed.
    """
    unknown = sorted(set(schemes) - set(SCHEMES))
    if unknown:
        raise ValueError(f"unknown Monte Carlo schemes {unknown}; they are {sorted(SCHEMES)}")
    if not 0.0 <= spread < 1.0:
        raise ValueError(f"spread must be in [0, 1), got {spread}")
    setup.check_runs([SCHEMES[s].outer for s in schemes])
    if plant_fmu is not None and any(not SCHEMES[s].idob for s in schemes):
        raise ValueError(f"around a plant FMU the samples change only the Idobs' model: the "
                         f"schemes without Idobs {[s for s in schemes if not SCHEMES[s].idob]} "
                         "would repeat one run; run them with the FMU's own parameters instead")
    ensure_fmus(fmus)
    foreign = None if plant_fmu is None else foreign_loops(plant_fmu, fmu_names)
    folder = fresh_folder(out, NAME)
    try:
        plants = [draw_plant(seed, i, spread, setup.nominal) for i in range(samples)]
        jobs = [(i, scheme) for i in range(samples) for scheme in schemes]
        items = [{"case": case(i, plants[i], scheme, i in set(invalid_samples), foreign, setup),
                  "experiment": experiment(stop), "folder": str(folder / "runs"),
                  "fmus": str(Path(fmus).resolve()), "traces": traces, "reuse": reuse}
                 for i, scheme in jobs]
        records = run_tasks(run_case_task, items, workers, scheduler, progress,
                            label="monte carlo")
        drawn = "plant" if foreign is None else "nominal"      # what the sample scaled
        results = [{"index": i, "error": None,
                    drawn: recorded_model(plants[i])} for i in range(samples)]
        for (i, scheme), record in zip(jobs, records):
            results[i][scheme] = _scheme_result(record)
            if record.get("error"):
                results[i]["error"] = " | ".join(str(record["error"]).splitlines()[:4])
        summary = {"samples": samples, "spread": spread, "seed": seed, "stop_time": stop,
                   "perturbed": drawn if foreign is None else "nominal (the Idobs' model)",
                   **({} if foreign is None else {"plant_fmu": str(plant_fmu),
                                                  "fmu_names": list(fmu_names)}),
                   **({} if setup is PAPER_SETUP else {"plant": setup.name,
                                                       "alphas": dict(setup.recommended)}),
                   **summarise(results, schemes)}
        _write_csv(folder / "samples.csv", results, schemes)
        summary["figure"] = plot(results, folder, "plants" if foreign is None else
                                 "nominal models").name
        write_text(folder / "samples.json", json.dumps(results, indent=1, allow_nan=False))
        write_text(folder / "metrics.json", json.dumps(summary, indent=2, allow_nan=False))
        publish(folder, out, NAME)
    finally:
        remove_folder(folder)   # only if it was not published
    return summary


def main(argv=None, prog: str = "python -m scenarios.studies.monte_carlo") -> int:
    parser = Parser(prog, "Monte Carlo robustness study on Dask",
                    f"{prog} --samples 4 --fmu-set native")
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--spread", type=float, default=None,
                        help="p: factors uniform in [1 - p, 1 + p] (default 0.1, or the "
                             "plant file's [monte_carlo] spread)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS)
    add_fmu_options(parser, dask=True)
    parser.add_argument("--stop-time", type=float, default=1500.0)
    parser.add_argument("--scheme", nargs="+", choices=tuple(SCHEMES), default=None,
                        help="the schemes to run (default all; with --plant-fmu those with "
                             "the Idobs)")
    parser.add_argument("--invalid-sample", type=int, action="append", default=[],
                        help="give this sample an invalid Idob design (tests the failure path)")
    parser.add_argument("--keep-traces", action="store_true",
                        help="also keep every run's CSV and .ssp (under monte_carlo/runs/)")
    add_plant_fmu_options(parser)       # the samples then perturb the Idobs' nominal model
    add_plant_options(parser)
    args = parser.parse_args(argv)
    quiet(args.verbose)
    args.out = plant_fmu_out(parser, args)
    setup = plant_setup_of(parser, args)
    try:
        setup.check_runs([SCHEMES[s].outer for s in args.scheme or ()])
    except ValueError as error:
        parser.error(f"--scheme: {error}")
    spread = args.spread if args.spread is not None else setup.spread
    runs = [s for s in SCHEMES if (SCHEMES[s].idob or args.plant_fmu is None)
            and setup.runs(SCHEMES[s].outer)]
    summary = run_monte_carlo(args.samples, spread, args.seed, args.out,
                              fmu_folder(args.fmus, args.fmu_set),
                              args.workers, args.scheduler, args.stop_time, args.invalid_sample,
                              schemes=tuple(args.scheme or runs), traces=args.keep_traces,
                              plant_fmu=args.plant_fmu, fmu_names=args.fmu_names, setup=setup)
    for scheme in summary["schemes"]:
        s = summary[scheme]
        medians = [f"{s[k]['median']:.3g}" if s[k] else "none" for k in ("IAE_y1", "IAE_y2")]
        print(f"{scheme}: {s['stable']}/{s['samples']} stable; median IAE "
              f"{medians[0]} (y1), {medians[1]} (y2)")
    for index, reason in summary["failed_samples"].items():
        print(f"sample {index} failed: {reason}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
