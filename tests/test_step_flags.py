"""Truthful step flags (issue 18 item 5): every FMU takes the steps its flags allow.

Every FMU of every set (Python, native FMI 2.0 and 3.0, the loop FMUs) declares
``canHandleVariableCommunicationStepSize="true"``, no ``fixedInternalStepSize`` and (FMI
3.0) ``maxOutputDerivativeOrder="0"``; so each must run a stop time of 0.25 s with an
output interval of 0.1 s (steps of 0.1, 0.1 and a last one of 0.05 s) and a step of
0.37 s, in FMPy, with every parameter at its default.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from components.loops import LOOPS
from components.system import COMPONENTS

#: (set, model): every FMU the build writes
FMUS = ([("python", name) for name in COMPONENTS] + [("native", name) for name in COMPONENTS]
        + [("native", name) for name in LOOPS] + [("fmi3", name) for name in COMPONENTS])


def _path(fmu_dir: Path, fmu_set: str, name: str) -> Path:
    return {"python": fmu_dir, "native": fmu_dir / "native", "fmi3": fmu_dir / "fmi3"}[
        fmu_set] / f"{name}.fmu"


@pytest.mark.parametrize("fmu_set, name", FMUS)
def test_the_flags_say_any_step_and_the_fmu_takes_it(fmu_dir, fmu_set, name):
    path = _path(fmu_dir, fmu_set, name)
    md = read_model_description(str(path))
    cs = md.coSimulation
    assert md.fmiVersion == ("3.0" if fmu_set == "fmi3" else "2.0")
    assert cs.canHandleVariableCommunicationStepSize is True
    assert getattr(cs, "fixedInternalStepSize", None) is None
    if fmu_set == "fmi3":
        assert cs.maxOutputDerivativeOrder == 0
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    for stop, interval in ((0.25, 0.1), (0.74, 0.37)):
        result = simulate_fmu(str(path), stop_time=stop, output_interval=interval,
                              output=outputs)
        assert result["time"][-1] == pytest.approx(stop, abs=1e-12)
        assert len(result) == 4 if interval == 0.1 else len(result) == 3
        assert all(np.all(np.isfinite(result[n])) for n in outputs)
