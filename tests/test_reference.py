"""The reference simulator's Fig. 6 run with the documented defaults."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from components.reference import simulate
from components.runtime.errors import SimulationError
from components.runtime.timing import number_of_steps
from components.system import loop_parameters


#: ``python -m components.reference`` as the interpreter runs it (runpy, the module as
#: ``__main__``), with every peak that ``fig6_iae`` measures (``components.metrics.
#: peak_deviation``, which it imports when called) written to stderr as JSON at the end
RUN_AS_MAIN_RECORDING_PEAKS = """
import json, runpy, sys
import components.metrics as metrics
peaks, peak_deviation = [], metrics.peak_deviation
def recorded(e):
    peaks.append(peak_deviation(e))
    return peaks[-1]
metrics.peak_deviation = recorded
try:
    runpy.run_module("components.reference", run_name="__main__", alter_sys=True)
finally:
    print("peaks " + json.dumps(peaks), file=sys.stderr)
"""


def test_fig6_defaults_keep_both_schemes_stable_and_print_iae():
    """The module's command prints both schemes' IAE; the defaults keep both stable.

    The values checked are those of the command's own two Fig. 6 runs (not a second pair
    in this process): the IAE it prints and the peaks its ``fig6_iae`` measured, in its
    order (IDOB-FUZZY y1, y2, then FUZZY y1, y2).
    """
    result = subprocess.run([sys.executable, "-c", RUN_AS_MAIN_RECORDING_PEAKS],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stdout.splitlines() if "IAE y1" in line]
    assert [line.split(":")[0].strip() for line in lines] == ["IDOB-FUZZY", "FUZZY"]
    peaks = iter(json.loads(result.stderr.rsplit("peaks ", 1)[1]))
    values = {}
    for line in lines:
        scheme, printed = line.split(":", 1)
        iae = dict(re.findall(r"IAE (y[12]) = ([^,\s]+)", printed))
        assert sorted(iae) == ["y1", "y2"], line
        values[scheme.strip()] = {y: {"IAE": float(iae[y]), "peak": next(peaks)} for y in ("y1", "y2")}
    assert next(peaks, None) is None                 # the four outputs' peaks, no more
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
