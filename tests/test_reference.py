"""The reference simulator's Fig. 6 run with the documented defaults."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from components.reference import fig6_iae, simulate
from components.runtime.errors import SimulationError
from components.runtime.timing import number_of_steps
from components.system import loop_parameters


def test_fig6_defaults_keep_both_schemes_stable_and_print_iae():
    result = subprocess.run([sys.executable, "-m", "components.reference"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stdout.splitlines() if "IAE y1" in line]
    assert [line.split(":")[0].strip() for line in lines] == ["IDOB-FUZZY", "FUZZY"]
    values = fig6_iae()
    for scheme in ("IDOB-FUZZY", "FUZZY"):
        for output in ("y1", "y2"):
            assert math.isfinite(values[scheme][output]["IAE"])
            # stable: a sinusoid of amplitude 0.1 leaves deviations well below 1
            assert values[scheme][output]["peak"] < 0.2


def test_failure_keeps_the_results_so_far():
    # a disturbance whose sum with the noise overflows the plant's output from t = 20 s
    huge = {"d_out1_step_amplitude": 1e308, "d_out1_step_time": 20.0,
            "n1_step_amplitude": 1e308, "n1_step_time": 20.0}
    with pytest.raises(SimulationError, match="make an output non-finite") as info:
        simulate(loop_parameters(excitation=huge), 0.1, 60.0)
    rows = info.value.results
    assert len(rows) == 200 and rows["time"][-1] == pytest.approx(19.9)
    assert np.all(np.isfinite(rows["plant.y1"]))


@pytest.mark.parametrize("start, stop, step, message", [
    (0.0, 10.0, 0.0, "step_size must be finite and > 0"),
    (0.0, 10.0, 0.3, "not a whole number of steps"),
    (5.0, 1.0, 0.1, "start_time <= stop_time"),
])
def test_bad_run_lengths_are_refused(start, stop, step, message):
    with pytest.raises(ValueError, match=message):
        number_of_steps(start, stop, step)
