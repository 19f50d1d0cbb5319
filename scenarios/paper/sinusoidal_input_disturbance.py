"""Fig. 6: sinusoidal input disturbances, every scheme with and without the Idobs.

``d_in1 = d_in2 = 0.1 sin(0.01 t)`` from t = 0, real plant, H = 0.1 s,
1500 s. Panel (b) compares each Idob's estimate with the actual input
disturbance; the estimate also carries the cross-coupling and the model
error, which is what it is for.
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.paper.sinusoidal_input_disturbance")

import numpy as np

from components.system import FIG6_EXCITATION

from .. import plots
from ..api import Case, Experiment, Scenario, scenario_main
from ..plant_setup import PAPER_SETUP, PlantSetup
from ..schemes import paper_cases

EXCITATION = FIG6_EXCITATION


def cases(plant: PlantSetup = PAPER_SETUP) -> list[Case]:
    """Every scheme at its alphas, and without the Idobs."""
    return paper_cases(EXCITATION, plant)


def dominant_frequency(t, y) -> float:
    """Angular frequency (rad/s) of the largest spectral peak of ``y`` (mean removed)."""
    if len(y) < 16:
        raise ValueError(f"the dominant frequency needs at least 16 samples, got {len(y)}")
    y = np.asarray(y) - np.mean(y)
    spectrum = np.abs(np.fft.rfft(y * np.hanning(len(y))))
    frequencies = np.fft.rfftfreq(len(y), d=t[1] - t[0]) * 2 * np.pi
    return float(frequencies[1 + int(np.argmax(spectrum[1:]))])


def extra(scenario, results):
    """Dominant fluctuation frequency of each output after the transient."""
    out = {}
    for r in results:
        if r.error:
            continue
        t = r.data["time"]
        keep = t >= scenario.setup.transient
        out[r.case.key] = {f"y{i}_dominant_frequency_rad_s":
                           dominant_frequency(t[keep], r.data[f"plant.y{i}"][keep])
                           for i in (1, 2)}
    return out


def plot(scenario, results, folder):
    data = next(r.data for r in results if len(r.data))
    actual = {i: (f"actual d_in{i}", (data["time"], data[f"excitation.d_in{i}"])) for i in (1, 2)}
    return plots.save(plots.disturbance_figures(scenario, results, actual), folder)


def build(plant: PlantSetup = PAPER_SETUP) -> Scenario:
    return Scenario("sinusoidal_input_disturbance", "Fig. 6: sinusoidal input disturbances",
                    cases(plant), Experiment(1500.0, input_disturbance=True, transient=300.0,
                                             persistent=True), plot=plot, extra_metrics=extra,
                    plant=plant)


if __name__ == "__main__":
    raise SystemExit(scenario_main(build))
