"""Remark 4 and the alpha trade-off: measurement noise on y, small vs large alpha.

Gaussian noise (std 0.005 on y1, 0.02 on y2, held 0.1 s) all along, and
the step output disturbances of Fig. 4 (0.1 on y1 at 600 s, 0.1 on y2 at
1100 s) after a noise-only stretch. A small alpha rejects the steps faster
and passes more noise into u; an alpha below the stability bound makes the
loop diverge (the ``alpha = 4`` cases of IDOB-FUZZY and IDOB-MPC,
measured, not plotted). Every scheme of :mod:`scenarios.schemes` runs.
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.paper.measurement_noise")

import numpy as np

from .. import plots
from ..api import Case, Experiment, Scenario, scenario_main
from ..plant_setup import PAPER_SETUP, PlantSetup
from ..schemes import SCHEMES, paper_cases, scheme_cases

NOISE = {"n1_noise_std": 0.005, "n2_noise_std": 0.02,
         "n1_noise_period": 0.1, "n2_noise_period": 0.1}
STEPS = {"d_out1_step_amplitude": 0.1, "d_out1_step_time": 600.0,
         "d_out2_step_amplitude": 0.1, "d_out2_step_time": 1100.0}
NOISE_ONLY_UNTIL = 600.0
#: an alpha below both loops' predicted bounds on the paper's plant: the loop should go
#: unstable (``PAPER_SETUP.below_bound``; another plant has its own)
UNSTABLE_ALPHA = PAPER_SETUP.below_bound["mpc"]


def below_bound_keys(plant: PlantSetup) -> set[str]:
    """The keys of the IDOB-FUZZY and IDOB-MPC cases at the alpha below the bound."""
    return {SCHEMES[name].idob_key(alpha) for name, alpha in plant.below_bound.items()
            if plant.runs(name)}


def cases(plant: PlantSetup = PAPER_SETUP) -> list[Case]:
    """Every scheme at its alphas and without the Idobs; IDOB-FUZZY and IDOB-MPC at the
    alpha below the bound (:data:`UNSTABLE_ALPHA` on the paper's plant)."""
    excitation = {**NOISE, **STEPS}
    return paper_cases(excitation, plant) + [
        c for name in ("fuzzy", "mpc") if plant.runs(name) and name in plant.below_bound
        for c in scheme_cases(SCHEMES[name], excitation, (plant.below_bound[name],),
                              with_baseline=False, setup=plant)]


def extra(scenario, results):
    """Noise in the true outputs and in u over the noise-only stretch; divergence."""
    out = {}
    for r in results:
        if not len(r.data):
            continue
        t = r.data["time"]
        quiet = (t >= 100.0) & (t < NOISE_ONLY_UNTIL)
        entry = {"diverged": bool(r.error) or not np.all(np.abs(r.data["plant.y2"]) < 10.0)}
        for i in (1, 2):
            entry[f"y{i}_std_noise_only"] = float(np.std(r.data[f"plant.y{i}"][quiet]))
            entry[f"n{i}_std_noise_only"] = float(np.std(r.data[f"excitation.n{i}"][quiet]))
            entry[f"u{i}_total_variation_noise_only"] = float(
                np.sum(np.abs(np.diff(r.data[f"idob{i}.u"][quiet]))))
        entry["max_abs_y"] = float(max(np.max(np.abs(r.data[f"plant.y{i}"])) for i in (1, 2)))
        out[r.case.key] = entry
    return out


def plot(scenario, results, folder):
    shown = [r for r in results if r.case.key not in below_bound_keys(scenario.plant)]
    data = next(r.data for r in shown if len(r.data))
    actual = plots.input_equivalent(data, scenario.plant.static_gain())
    return plots.save(plots.disturbance_figures(scenario, shown, actual), folder)


def build(plant: PlantSetup = PAPER_SETUP) -> Scenario:
    return Scenario("measurement_noise", "Remark 4: measurement noise and the alpha trade-off",
                    cases(plant), Experiment(1500.0, events={1: 600.0, 2: 1100.0},
                                             persistent=True),
                    plot=plot, extra_metrics=extra, plant=plant)


if __name__ == "__main__":
    raise SystemExit(scenario_main(build))
