"""Tune the fuzzy PI gains (GE, GCE, GU of both loops) by the procedure of docs/studies.md.

    python -m scenarios.studies.tune_gains --output-span 2 --inference 0 [--start GE1 GCE1 GU1 GE2 GCE2 GU2]
    python -m scenarios.studies.tune_gains --plant plants/wood_berry.toml --output wb.json

What it minimises: the sum, over four runs of the reference simulator
(:func:`components.reference.simulate`, no FMUs) on the **nominal** plant
(:data:`components.runtime.plant.NOMINAL`, or the nominal model of the plant file
given with ``--plant``: the plant and the Idobs both take it), of the IAE
(:func:`components.metrics.iae`) of both loop errors ``r_i - y_i`` (true
outputs, no noise), each run's cost being

- ``IAE(e1) + IAE(e2)`` if the run is stable;
- ``UNSTABLE_PENALTY + min(IAE(e1) + IAE(e2), UNSTABLE_PENALTY)`` if it is
  unstable: an error leaves ``DIVERGENCE_LIMIT`` (ten times the step
  amplitude), or does not settle (still outside a 5 % band of its peak in the
  last 5 % of the run, :func:`components.metrics.settling_time`, the
  criterion of :mod:`scenarios.studies.alpha_sweep`);
- ``FAILED_RUN_COST`` if the run fails (an exception of the simulator or a
  non-finite value).

So the objective is always finite. The four runs (H = 0.1 s, 1500 s,
fuzzy sample time 1 s, ``u0`` unlimited) are FUZZY alone and IDOB-FUZZY at
alpha = 10 s (both loops), each with

- set-point steps of 0.1 on r1 at t = 0 and on r2 at t = 750 s (as
  :mod:`scenarios.paper.setpoint_tracking`);
- step output disturbances of 0.1 on y1 at t = 100 s and on y2 at t = 600 s
  (as :mod:`scenarios.paper.step_output_disturbance`).

With a shorter ``stop_time`` every event time scales with it (the tests use
that). All six gains are optimised jointly (the loops are coupled, g21 most,
and the objective is one sum), by Nelder-Mead (:func:`scipy.optimize.minimize`)
on ``log |gain|``: magnitudes stay positive and the sign of GU is fixed by the
loop direction, the sign of the nominal ``g_ii`` gain (loop 1 negative for the paper's
plant; :func:`components.gains.loop_directions`). The search starts from the magnitudes of
:data:`~components.runtime.fuzzy_pi.DEFAULT_GAINS` (or ``--start``) with those
signs, and the initial simplex steps each log-gain by ``log 1.5``. A plant file's
elements may take either form (the reference simulator's blocks take both). The result
is rounded to two significant digits (:func:`components.gains.round_significant`, half away from zero) and
evaluated again.
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.studies.tune_gains")

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import minimize

from components.atomic import write_text
from components.commands import Parser, quiet
from components.metrics import iae, settling_time
from components.reference import simulate
from components.runtime.errors import SimulationError
from components.runtime.fuzzy_pi import DEFAULT_GAINS
from components.runtime.plant import NOMINAL
from components.gains import checked_gains as _checked_gains
from components.gains import loop_directions, recorded_model, round_gains
from components.system import loop_parameters

__all__ = ["Experiment", "experiments", "run_cost", "objective", "tune", "main"]

STEP_SIZE = 0.1
STOP_TIME = 1500.0
ALPHA = 10.0
AMPLITUDE = 0.1
DIVERGENCE_LIMIT = 10 * AMPLITUDE
UNSTABLE_PENALTY = 1e4
FAILED_RUN_COST = 1e5
INITIAL_LOG_STEP = math.log(1.5)
#: the scenarios' event times at their 1500-s horizon
SETPOINT_TIMES = {"r1": 0.0, "r2": 750.0}
DISTURBANCE_TIMES = {"d_out1": 100.0, "d_out2": 600.0}


@dataclass(frozen=True)
class Experiment:
    """One run of the objective.

    Attributes
    ----------
    name : str
        Label in reports.
    excitation : mapping
        Excitation parameters (``r1_step_amplitude`` ...).
    idob_enabled : bool
        IDOB-FUZZY (True) or FUZZY alone (False).
    stop_time : float
        End of the run in s (it starts at 0).
    """

    name: str
    excitation: Mapping[str, float]
    idob_enabled: bool
    stop_time: float


def experiments(stop_time: float = STOP_TIME) -> tuple[Experiment, ...]:
    """The four runs of the objective, event times scaled by ``stop_time / 1500``.

    Raises
    ------
    ValueError
        If ``stop_time`` is not a positive finite number of seconds.
    """
    if not (math.isfinite(stop_time) and stop_time > 0):
        raise ValueError(f"stop_time must be a positive finite time in s, got {stop_time}")
    scale = stop_time / STOP_TIME
    steps = {"setpoint": SETPOINT_TIMES, "output_disturbance": DISTURBANCE_TIMES}
    out = []
    for idob_enabled, scheme in ((False, "fuzzy"), (True, "idob_fuzzy")):
        for kind, times in steps.items():
            excitation = {}
            for signal, event_time in times.items():
                excitation[f"{signal}_step_amplitude"] = AMPLITUDE
                excitation[f"{signal}_step_time"] = event_time * scale
            out.append(Experiment(f"{scheme}_{kind}", excitation, idob_enabled, stop_time))
    return tuple(out)


def run_cost(gains: Mapping[int, Sequence[float]], experiment: Experiment, output_span: int = 1,
             inference: int = 0, alpha: float = ALPHA, step_size: float = STEP_SIZE,
             nominal: Mapping | None = None) -> float:
    """Cost of one run: its IAE, or the penalty of an unstable or failed run (module docstring).

    Parameters
    ----------
    gains : mapping int -> (GE, GCE, GU)
        Fuzzy gains of loops 1 and 2.
    experiment : Experiment
        The run.
    output_span, inference : int
        FuzzyPrefilter parameters (DESIGN section 6).
    alpha : float
        Idob filter time constant (both loops) when the Idobs are enabled.
    step_size : float
        Communication step H in s.
    nominal : mapping, optional
        ``g11 .. g22`` -> ElementParameters: the plant run and the Idobs' model
        (:data:`~components.runtime.plant.NOMINAL` by default).

    Returns
    -------
    float
        Always finite.
    """
    nominal = NOMINAL if nominal is None else nominal
    parameters = loop_parameters(
        alpha=(alpha, alpha), idob_enabled=experiment.idob_enabled, plant_elements=nominal,
        nominal=nominal,
        gains=gains, excitation=experiment.excitation,
        fuzzy_extra={"output_span": output_span, "inference": inference})
    record = ["excitation.r1", "excitation.r2", "plant.y1", "plant.y2"]
    try:
        with np.errstate(all="ignore"):
            run = simulate(parameters, step_size, experiment.stop_time, 0.0, record)
    except (SimulationError, ValueError, ArithmeticError):
        return FAILED_RUN_COST
    errors = [run[f"excitation.r{i}"] - run[f"plant.y{i}"] for i in (1, 2)]
    if not all(np.all(np.isfinite(e)) for e in errors):
        return FAILED_RUN_COST
    total = sum(iae(run["time"], e) for e in errors)
    diverged = any(np.max(np.abs(e)) > DIVERGENCE_LIMIT for e in errors)
    unsettled = any(settling_time(run["time"], e) is None for e in errors)
    if diverged or unsettled or not math.isfinite(total):
        return UNSTABLE_PENALTY + min(total, UNSTABLE_PENALTY) if math.isfinite(total) \
            else 2 * UNSTABLE_PENALTY
    return total


def objective(gains, output_span: int = 1, inference: int = 0, alpha: float = ALPHA,
              stop_time: float = STOP_TIME, step_size: float = STEP_SIZE,
              runs: Sequence[Experiment] | None = None, nominal: Mapping | None = None) -> float:
    """The tuning objective: the sum of :func:`run_cost` over the runs.

    Parameters
    ----------
    gains : mapping int -> (GE, GCE, GU)
        Fuzzy gains of loops 1 and 2.
    output_span, inference : int
        FuzzyPrefilter parameters.
    alpha : float
        Idob filter time constant of the IDOB-FUZZY runs.
    stop_time : float
        Horizon of every run; the event times scale with it (:func:`experiments`).
    step_size : float
        Communication step H in s.
    runs : sequence of Experiment, optional
        Replace :func:`experiments` ``(stop_time)``.
    nominal : mapping, optional
        The plant of the runs and the Idobs' model (:func:`run_cost`).

    Returns
    -------
    float
        Finite; a gain set with a non-finite gain costs ``FAILED_RUN_COST`` per run.
    """
    gains = _checked_gains(gains)
    runs = experiments(stop_time) if runs is None else tuple(runs)
    if not all(math.isfinite(v) for values in gains.values() for v in values):
        return FAILED_RUN_COST * len(runs)
    return float(sum(run_cost(gains, run, output_span, inference, alpha, step_size, nominal)
                     for run in runs))


def _to_gains(log_magnitudes, directions) -> dict[int, tuple[float, float, float]]:
    m = np.exp(np.clip(np.asarray(log_magnitudes, dtype=float), -700.0, 700.0))
    return {1: (m[0], m[1], directions[1] * m[2]), 2: (m[3], m[4], directions[2] * m[5])}


def tune(start=DEFAULT_GAINS, output_span: int = 1, inference: int = 0, alpha: float = ALPHA,
         stop_time: float = STOP_TIME, max_evaluations: int = 400, xatol: float = 0.01,
         fatol: float = 0.01, log=print, nominal: Mapping | None = None) -> dict:
    """Nelder-Mead on the six log-gains from ``start``, then round to two digits.

    Parameters
    ----------
    start : mapping int -> (GE, GCE, GU)
        Initial gains; the signs of their GU are replaced by the loop directions.
    output_span, inference, alpha, stop_time
        As in :func:`objective`.
    max_evaluations : int
        Bound on objective evaluations.
    xatol, fatol : float
        Nelder-Mead tolerances on the log-gains and on the objective.
    log : callable or None
        Receives one progress line per new best point.
    nominal : mapping, optional
        The plant of the runs and the Idobs' model (:func:`run_cost`); the loop
        directions are the signs of its diagonal gains.

    Returns
    -------
    dict
        ``start``, ``start_objective``, ``optimum`` (unrounded), ``optimum_objective``,
        ``gains`` (rounded), ``objective`` (at the rounded gains), ``directions``, the
        settings (``output_span``, ``inference``, ``alpha``, ``stop_time``), ``nominal``
        (each element's ``K, zero, T1, T2, delay``), ``evaluations``, ``converged``,
        ``message``, ``seconds``.
    """
    start = _checked_gains(start)
    if any(v == 0 for values in start.values() for v in values):
        raise ValueError(f"start gains must be non-zero (the search is on log |gain|), got {start}")
    nominal = NOMINAL if nominal is None else nominal
    directions = loop_directions(nominal)
    x0 = np.log([abs(v) for loop in (1, 2) for v in start[loop]])
    simplex = np.vstack([x0] + [x0 + INITIAL_LOG_STEP * np.eye(6)[k] for k in range(6)])
    best = {"value": math.inf, "count": 0, "first": None}
    began = time.perf_counter()

    def cost(x):
        value = objective(_to_gains(x, directions), output_span, inference, alpha, stop_time,
                          nominal=nominal)
        best["count"] += 1
        if best["first"] is None:
            best["first"] = value      # Nelder-Mead evaluates x0 first
        if value < best["value"]:
            best["value"] = value
            if log:
                shown = {k: tuple(float(f"{g:.4g}") for g in v) for k, v in _to_gains(x, directions).items()}
                log(f"[{best['count']:4d}, {time.perf_counter() - began:6.0f} s] {value:.5g} {shown}")
        return value

    result = minimize(cost, x0, method="Nelder-Mead", options={
        "initial_simplex": simplex, "maxfev": max_evaluations, "xatol": xatol, "fatol": fatol})
    optimum = _to_gains(result.x, directions)
    gains = round_gains(optimum)
    return {"start": {k: list(v) for k, v in start.items()}, "start_objective": best["first"],
            "optimum": {k: [float(g) for g in v] for k, v in optimum.items()},
            "optimum_objective": float(result.fun),
            "gains": {k: list(v) for k, v in gains.items()},
            "objective": objective(gains, output_span, inference, alpha, stop_time,
                                   nominal=nominal),
            "directions": {k: float(v) for k, v in directions.items()},
            "output_span": output_span, "inference": inference, "alpha": alpha,
            "stop_time": stop_time,
            "nominal": recorded_model(nominal),
            "evaluations": best["count"], "converged": bool(result.success),
            "message": str(result.message), "seconds": time.perf_counter() - began}


def main(argv=None, prog: str = "python -m scenarios.studies.tune_gains") -> int:
    """Command line: tune, print the result, optionally write it as JSON."""
    parser = Parser(prog, __doc__.split("\n")[0],
                    f"{prog} --output-span 2 --inference 0 --output span2.json")
    parser.add_argument("--output-span", type=int, choices=(1, 2), default=1)
    parser.add_argument("--inference", type=int, choices=(0, 1), default=0)
    parser.add_argument("--start", type=float, nargs=6, metavar=("GE1", "GCE1", "GU1", "GE2", "GCE2", "GU2"),
                        help="initial gains (default: DEFAULT_GAINS)")
    parser.add_argument("--alpha", type=float, default=ALPHA, help="Idob alpha in s (default 10)")
    parser.add_argument("--stop-time", type=float, default=STOP_TIME, help="horizon in s (default 1500)")
    parser.add_argument("--max-evaluations", type=int, default=400)
    parser.add_argument("--output", help="write the result as JSON to this file")
    parser.add_argument("--plant", type=Path, metavar="PLANT.toml",
                        help="tune on this plant file's nominal model (default: the paper's)")
    args = parser.parse_args(argv)
    quiet(args.verbose)
    nominal, plant_name = None, "grinding_circuit"
    if args.plant is not None:
        from components.plant_file import PlantFileError, load_plant
        try:
            plant = load_plant(args.plant)
        except PlantFileError as error:
            parser.error(str(error))
        nominal, plant_name = plant.elements("nominal"), plant.name
        print(f"tuning on the nominal model of {plant.title} ({args.plant}); loop directions "
              f"{loop_directions(nominal)}")
    start = DEFAULT_GAINS if args.start is None else {1: tuple(args.start[:3]), 2: tuple(args.start[3:])}
    result = tune(start, args.output_span, args.inference, args.alpha, args.stop_time,
                  args.max_evaluations, nominal=nominal)
    result["plant"] = plant_name
    def shown(gains):
        return "; ".join(f"loop {k}: " + ", ".join(f"{g:.4g}" for g in v) for k, v in gains.items())
    print(f"output_span {args.output_span}, inference {args.inference}: "
          f"{result['evaluations']} evaluations in {result['seconds']:.0f} s, {result['message']}")
    print(f"start   {shown(result['start'])}: objective {result['start_objective']:.5g}")
    print(f"optimum {shown(result['optimum'])}: objective {result['optimum_objective']:.5g}")
    print(f"rounded {shown(result['gains'])}: objective {result['objective']:.5g}")
    if args.output:
        write_text(Path(args.output), json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
