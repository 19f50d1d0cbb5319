"""Fig. 4: step output disturbances on y1 and y2, every scheme with and without the Idobs.

A step of 0.1 on y1 at t = 100 s and of 0.1 on y2 at t = 600 s (the paper
gives no amplitudes or times), real plant, H = 0.1 s, 1500 s. Panel (b)
compares each Idob's estimate with the steady-state input equivalent
``G(0)^-1 d_out`` of the output disturbances. The cases are
:func:`scenarios.schemes.paper_cases`: IDOB-FUZZY / FUZZY, IDOB-MPC / MPC
and the span-2 fuzzy PI.
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.paper.step_output_disturbance")

from .. import plots
from ..api import Case, Experiment, Scenario, scenario_main
from ..plant_setup import PAPER_SETUP, PlantSetup
from ..schemes import paper_cases

EXCITATION = {"d_out1_step_amplitude": 0.1, "d_out1_step_time": 100.0,
              "d_out2_step_amplitude": 0.1, "d_out2_step_time": 600.0}


def cases(excitation=EXCITATION, plant: PlantSetup = PAPER_SETUP) -> list[Case]:
    """Every scheme at its alphas, and without the Idobs."""
    return paper_cases(excitation, plant)


def extra(scenario, results):
    """How far each Idob's final estimate is from ``G(0)^-1 d_out``."""
    out = {}
    for r in results:
        if r.error or not r.case.idob:
            continue
        actual = plots.input_equivalent(r.data, scenario.plant.static_gain())
        out[r.case.key] = {}
        for i in (1, 2):
            target = actual[i][1][1][-1]
            out[r.case.key][f"d_hat{i}_final_relative_error"] = float(
                abs(r.data[f"idob{i}.d_hat"][-1] - target) / abs(target))
    return out


def plot(scenario, results, folder):
    data = next(r.data for r in results if len(r.data))
    actual = plots.input_equivalent(data, scenario.plant.static_gain())
    return plots.save(plots.disturbance_figures(scenario, results, actual), folder)


def build(plant: PlantSetup = PAPER_SETUP) -> Scenario:
    return Scenario("step_output_disturbance", "Fig. 4: step output disturbances",
                    cases(plant=plant), Experiment(1500.0, events={1: 100.0, 2: 600.0}),
                    plot=plot, extra_metrics=extra, plant=plant)


if __name__ == "__main__":
    raise SystemExit(scenario_main(build))
