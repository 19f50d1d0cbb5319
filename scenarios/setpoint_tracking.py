"""Remark 3: with the Idobs, the real plant tracks set points like the nominal one.

Set-point steps of 0.1 on r1 at t = 0 and on r2 at t = 750 s. Cases: the
real plant with the Idobs (IDOB-FUZZY), the nominal plant without them
(the behaviour the Idobs should restore) and the real plant without them;
and, to separate the model error from the cross-coupling that the Idobs
also cancel, the nominal plant with the Idobs.
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.setpoint_tracking")

import numpy as np

from components.runtime.plant import NOMINAL

from . import plots
from .api import Case, Scenario, loop_parameters, scenario_main

EXCITATION = {"r1_step_amplitude": 0.1, "r1_step_time": 0.0,
              "r2_step_amplitude": 0.1, "r2_step_time": 750.0}


def cases() -> list[Case]:
    return [
        Case("real_idob_fuzzy", "real plant, IDOB-FUZZY", loop_parameters(excitation=EXCITATION)),
        Case("nominal_fuzzy", "nominal plant, FUZZY",
             loop_parameters(idob_enabled=False, plant_elements=NOMINAL, excitation=EXCITATION),
             idob=False),
        Case("real_fuzzy", "real plant, FUZZY",
             loop_parameters(idob_enabled=False, excitation=EXCITATION), idob=False),
        Case("nominal_idob_fuzzy", "nominal plant, IDOB-FUZZY",
             loop_parameters(plant_elements=NOMINAL, excitation=EXCITATION)),
    ]


def extra(scenario, results):
    """Largest distance of each response from each nominal-plant response."""
    by_key = {r.case.key: r.data for r in results if not r.error}
    out = {}
    for reference in ("nominal_fuzzy", "nominal_idob_fuzzy"):
        if reference not in by_key:
            continue
        nominal = by_key[reference]
        for key, data in by_key.items():
            if key != reference:
                out.setdefault(key, {}).update({
                    f"y{i}_max_distance_from_{reference}":
                    float(np.max(np.abs(data[f"plant.y{i}"] - nominal[f"plant.y{i}"])))
                    for i in (1, 2)})
    return out


def plot(scenario, results, folder):
    return plots.save(plots.tracking_figures(scenario, results), folder)


def build() -> Scenario:
    return Scenario("setpoint_tracking", "Remark 3: set-point tracking", cases(),
                    events={1: 0.0, 2: 750.0}, plot=plot, extra_metrics=extra)


if __name__ == "__main__":
    raise SystemExit(scenario_main(build))
