"""Remark 3: with the Idobs, the real plant tracks set points like the nominal one.

Set-point steps of 0.1 on r1 at t = 0 and on r2 at t = 750 s. Cases: the
real plant with the Idobs (IDOB-FUZZY), the nominal plant without them
(the behaviour the Idobs should restore) and the real plant without them;
and, to separate the model error from the cross-coupling that the Idobs
also cancel, the nominal plant with the Idobs. The same cases of the
IDOB-MPC loop (its real-plant cases at every alpha of
:mod:`scenarios.schemes`), and the span-2 fuzzy PI on the real plant.
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.paper.setpoint_tracking")

import numpy as np

from components.system import MPC_LOOP

from .. import plots
from ..api import Case, Experiment, Scenario, loop_parameters, scenario_main
from ..plant_setup import PAPER_SETUP, PlantSetup
from ..schemes import SCHEMES, scheme_cases, scheme_of

EXCITATION = {"r1_step_amplitude": 0.1, "r1_step_time": 0.0,
              "r2_step_amplitude": 0.1, "r2_step_time": 750.0}


def remark3_cases(plant: PlantSetup = PAPER_SETUP) -> dict[str, tuple[str, str, str, str]]:
    """Remark 3's cases of each scheme that runs on ``plant``: (real plant with the Idobs,
    real plant without them, nominal plant without them, nominal plant with them)."""
    keys = {"fuzzy": ("real_idob_fuzzy", "real_fuzzy", "nominal_fuzzy", "nominal_idob_fuzzy"),
            "mpc": (SCHEMES["mpc"].idob_key(plant.recommended["mpc"]), "mpc", "nominal_mpc",
                    "nominal_idob_mpc")}
    return {name: cases for name, cases in keys.items() if plant.runs(name)}


#: Remark 3's cases on the paper's plant (the claims')
REMARK3_CASES = remark3_cases()


def cases(plant: PlantSetup = PAPER_SETUP) -> list[Case]:
    """IDOB-FUZZY and FUZZY on the real and the nominal plant (Remark 3), the same for the
    MPC loop (IDOB-MPC at its alphas on the real plant, at the recommended alpha on the
    nominal one), and the span-2 fuzzy PI on the real plant: those that run on ``plant``."""
    out = []
    if plant.runs("fuzzy"):
        fuzzy = {"alpha": (plant.recommended["fuzzy"],) * 2, "excitation": EXCITATION}
        real, nominal = plant.loop_kwargs("fuzzy"), plant.loop_kwargs("fuzzy", "nominal")
        out += [
            Case("real_idob_fuzzy", "real plant, IDOB-FUZZY", loop_parameters(**real, **fuzzy)),
            Case("nominal_fuzzy", "nominal plant, FUZZY",
                 loop_parameters(idob_enabled=False, **nominal, **fuzzy), idob=False),
            Case("real_fuzzy", "real plant, FUZZY",
                 loop_parameters(idob_enabled=False, **real, **fuzzy), idob=False),
            Case("nominal_idob_fuzzy", "nominal plant, IDOB-FUZZY",
                 loop_parameters(**nominal, **fuzzy)),
        ]
    if plant.runs("mpc"):
        mpc, alpha = SCHEMES["mpc"], plant.recommended["mpc"]
        nominal = plant.loop_kwargs("mpc", "nominal")
        out += scheme_cases(mpc, EXCITATION, setup=plant) + [
            Case("nominal_mpc", "nominal plant, MPC",
                 mpc.parameters(idob_enabled=False, excitation=EXCITATION, **nominal),
                 idob=False, topology=MPC_LOOP),
            Case("nominal_idob_mpc", f"nominal plant, IDOB-MPC, alpha = {alpha:g} s",
                 mpc.parameters(alpha=(alpha,) * 2, excitation=EXCITATION, **nominal),
                 topology=MPC_LOOP),
        ]
    if plant.runs("fuzzy_span2"):
        out += scheme_cases(SCHEMES["fuzzy_span2"], EXCITATION, setup=plant)
    return out


def extra(scenario, results):
    """Largest distance of each response from each nominal-plant response."""
    by_key = {r.case.key: r.data for r in results if not r.error}
    out = {}
    references = [key for keys in remark3_cases(scenario.plant).values() for key in keys[2:]]
    for reference in references:
        if reference not in by_key:
            continue
        nominal = by_key[reference]
        for key, data in by_key.items():
            if key != reference and scheme_of(key) == scheme_of(reference):
                out.setdefault(key, {}).update({
                    f"y{i}_max_distance_from_{reference}":
                    float(np.max(np.abs(data[f"plant.y{i}"] - nominal[f"plant.y{i}"])))
                    for i in (1, 2)})
    return out


def plot(scenario, results, folder):
    return plots.save(plots.tracking_figures(scenario, results), folder)


def build(plant: PlantSetup = PAPER_SETUP) -> Scenario:
    return Scenario("setpoint_tracking", "Remark 3: set-point tracking", cases(plant),
                    Experiment(1500.0, events={1: 0.0, 2: 750.0}), plot=plot,
                    extra_metrics=extra, plant=plant)


if __name__ == "__main__":
    raise SystemExit(scenario_main(build))
