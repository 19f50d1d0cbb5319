"""The alpha trade-off: sweep alpha (both loops), co-simulate each, draw the predicted bound.

Grid ``alpha = 1.25^k`` s. Each point runs the real plant with IDOB-FUZZY
(default fuzzy gains, H = 0.1 s, 2000 s) under step output disturbances on
both outputs at t = 50 s, twice: with a small amplitude (0.001, where the
linearisation about the origin holds) and with the Fig. 4 amplitude (0.1).
A run is unstable if it fails, or if an output is still outside a 5 % band
of its peak in the last 5 % of the run (it diverges or does not settle).

``metrics.json`` holds ``predicted_alpha_min`` (the sampled-loop analysis,
:func:`components.analysis.sampled_loop.predicted_alpha_min`) and
``simulated_alpha_min`` (the smallest grid alpha from which every small-signal
run is stable), plus the large-signal boundary; the figure plots IAE,
settling time and total variation of u against alpha with the predicted
bound. Every run leaves its CSV and ``.ssp``. The runs go to Dask
(:mod:`scenarios.parallel`).

    python -m scenarios.alpha_sweep [--workers 2 | --scheduler tcp://host:8786]
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.alpha_sweep")

import argparse
import json
import math
import shutil
from pathlib import Path

from components.analysis.sampled_loop import predicted_alpha_min
from components.atomic import atomic_path, write_text
from components.system import loop_parameters

from .api import (DEFAULT_FMUS, DEFAULT_RESULTS, FMU_SETS, ensure_fmus, fmu_folder,
                  fresh_folder, publish)
from .parallel import run_case_task, run_tasks
from .runner import Case, Experiment

NAME = "alpha_sweep"
RATIO = 1.25
GRID_EXPONENTS = range(3, 19)          # 1.95 s ... 55.5 s
STEP, STOP, EVENT = 0.1, 2000.0, 50.0
SMALL, LARGE = 0.001, 0.1


def grid(exponents=GRID_EXPONENTS) -> list[float]:
    return [RATIO ** k for k in exponents]


def case(alpha: float, amplitude: float) -> Case:
    """The sweep point: IDOB-FUZZY at ``alpha`` (both loops), steps of ``amplitude`` at EVENT."""
    excitation = {"d_out1_step_amplitude": amplitude, "d_out1_step_time": EVENT,
                  "d_out2_step_amplitude": amplitude, "d_out2_step_time": EVENT}
    return Case(f"alpha_{alpha:.4g}_amplitude_{amplitude:g}",
                f"IDOB-FUZZY, alpha = {alpha:.4g} s, steps of {amplitude:g}",
                loop_parameters(alpha=(alpha, alpha), excitation=excitation))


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


def boundary(runs: list[dict]) -> float | None:
    """Smallest grid alpha from which every run is stable (None if the largest is not)."""
    ordered = sorted(runs, key=lambda r: r["alpha"])
    best = None
    for run in reversed(ordered):
        if not run["stable"]:
            break
        best = run["alpha"]
    return best


def plot(runs: list[dict], predicted: float, folder: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    fig.suptitle("alpha sweep: real plant, IDOB-FUZZY, step output disturbances")
    panels = [("IAE", "IAE of y1 + y2"), ("settling_time", "settling time (s)"),
              ("total_variation_u", "total variation of u1 + u2")]
    for ax, (key, label) in zip(axes, panels):
        for amplitude, style, color in ((SMALL, "o-", "C0"), (LARGE, "s-", "C1")):
            rows = sorted((r for r in runs if r["amplitude"] == amplitude),
                          key=lambda r: r["alpha"])
            if not rows:
                continue
            scale = 1.0 if key == "settling_time" else 1.0 / amplitude
            stable = [(r["alpha"], r[key] * scale) for r in rows
                      if r["stable"] and r.get(key) is not None]
            if stable:
                ax.plot(*zip(*stable), style, ms=4, color=color,
                        label=f"steps {amplitude:g}" + ("" if scale == 1 else " (per unit step)"))
            unstable = [r["alpha"] for r in rows if not r["stable"]]
            if unstable:
                top = max((v for _, v in stable), default=1.0)
                ax.plot(unstable, [top * (1.05 if amplitude == SMALL else 1.12)] * len(unstable),
                        "x", color=color, label=f"unstable or not settled, steps {amplitude:g}")
        ax.axvline(predicted, color="k", ls="--", label=f"predicted bound {predicted:.3g} s")
        ax.set_ylabel(label)
        ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("alpha, both loops (s)")
    fig.tight_layout()
    path = folder / f"{NAME}.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def run_sweep(out: Path = DEFAULT_RESULTS, fmus: Path = DEFAULT_FMUS, alphas=None,
              amplitudes=(SMALL, LARGE), workers: int = 2, scheduler: str | None = None,
              stop: float = STOP, progress: bool | None = None) -> dict:
    """Run the sweep and write ``results/alpha_sweep/``; returns the metrics dict.

    The runs go to a fresh folder that replaces the old one when complete.
    """
    ensure_fmus(fmus)
    folder = fresh_folder(out, NAME)
    try:
        alphas = grid() if alphas is None else list(alphas)
        points = [(a, amp) for amp in amplitudes for a in alphas]
        items = [{"case": case(a, amp), "experiment": experiment(stop), "folder": str(folder),
                  "fmus": str(Path(fmus).resolve())} for a, amp in points]
        records = run_tasks(run_case_task, items, workers, scheduler, progress,
                            label="alpha sweep")
        runs = [summarise_point(a, amp, r) for (a, amp), r in zip(points, records)]
        predicted = predicted_alpha_min(STEP)
        small = [r for r in runs if r["amplitude"] == SMALL]
        large = [r for r in runs if r["amplitude"] == LARGE]
        summary = {"predicted_alpha_min": predicted,
                   "simulated_alpha_min": boundary(small) if small else None,
                   "simulated_alpha_min_large_signal": boundary(large) if large else None,
                   "grid_ratio": RATIO, "step_size": STEP, "stop_time": stop,
                   "small_amplitude": SMALL, "large_amplitude": LARGE, "runs": runs}
        summary["figure"] = plot(runs, predicted, folder).name
        write_text(folder / "metrics.json", json.dumps(summary, indent=2, allow_nan=False))
        publish(folder, out, NAME)
    finally:
        shutil.rmtree(folder, ignore_errors=True)   # only if it was not published
    return summary


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="alpha sweep against the predicted bound")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS)
    parser.add_argument("--fmus", type=Path, default=DEFAULT_FMUS)
    parser.add_argument("--fmu-set", choices=FMU_SETS, default="python",
                        help="the pythonfmu FMUs (default) or the native C ones")
    parser.add_argument("--workers", type=int, default=2, help="local Dask worker processes")
    parser.add_argument("--scheduler", default=None,
                        help="address of a running Dask scheduler (tcp://host:8786)")
    parser.add_argument("--span", type=int, default=None,
                        help="only this many grid steps either side of the prediction")
    parser.add_argument("--small-only", action="store_true",
                        help="skip the large-signal (0.1) runs")
    args = parser.parse_args(argv)
    alphas = None
    if args.span is not None:
        centre = math.floor(math.log(predicted_alpha_min(STEP)) / math.log(RATIO))
        alphas = grid(range(centre - args.span + 1, centre + args.span + 1))
    amplitudes = (SMALL,) if args.small_only else (SMALL, LARGE)
    summary = run_sweep(args.out, fmu_folder(args.fmus, args.fmu_set), alphas, amplitudes,
                        args.workers, args.scheduler)
    print(f"predicted alpha_min {summary['predicted_alpha_min']:.3g} s, simulated "
          f"{summary['simulated_alpha_min']} s (small steps), "
          f"{summary['simulated_alpha_min_large_signal']} s (steps of {LARGE:g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
