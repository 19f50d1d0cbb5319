"""Seeded random FMI call sequences against the five FMUs (issues 9 and 22, see fmi_fuzz.py).

Per FMU ``--fuzz-sequences`` sequences (default 500, seed 1), split over
fork-server workers on this pytest worker's cores (``fmi_fuzz.fair_jobs``): no
crash, no hang (a call silent for 60 s; the verdict never depends on the speed or
load of the machine), no fmi2Fatal, no call the validity model knows to be invalid
answered with fmi2OK, no non-finite output read with fmi2OK, no call spending more
work units than the bound of its FMU (``components.runtime.work.call_bound``,
counted by the FMU, not timed), and a refused call never changes a later result
(twin instances compared bit for bit). Run with ``-s`` to see the counts and the slowest call.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from components.runtime.work import call_bound
from fmi_fuzz import MODELS, fair_jobs, fuzz, report

SEED = 1


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_random_call_sequences(extracted, request, name):
    sequences = request.config.getoption("--fuzz-sequences")
    out = fuzz(name, extracted[name][1], seed=SEED, sequences=sequences, jobs=fair_jobs(4),
               timeout=60.0, shrink=10.0)
    text = report(out)
    print(text)
    assert out["sequences"] == sequences
    assert out["failures"] == 0, "\n" + text
    assert 0 <= out["work"] <= call_bound(name) == out["bound"]
    assert "slowest call:" in text and out["slowest"]["op"] is not None
    assert not out["refused_valid"], "\n" + text


# the 17 "refused although valid to the model" input writes of the MpcPrefilter fuzz on
# main (sequence 14, seed 1, reduced): with a limit the sample solves the QP, y1 = 1e308 is
# accepted between samples (the outputs are held), and at the next sample a finite write
# to y2 is refused because the prediction error with y1 overflows. The FMU is right; the
# validity model called that write valid. Now a finite write to a feedthrough input is
# "unsure" once an earlier value or a parameter is extreme.
HUGE_THEN_FINITE = [
    ["setup", "setup", 0.0, None, None],
    ["set", "set:parameter", "R", [14], [1.0]],          # u_max = 1: the QP path
    ["enter", "enter"], ["exit", "exit"],
    ["step", "step", 0.0, 1.0],
    ["set", "set:input", "R", [2], [1e308]],              # y1, between samples
    ["step", "step", 1.0, 4.0],                           # to the sample at t = 5
    ["set", "set:input", "R", [3], [1.232240519030318]],  # y2
]


def test_a_finite_write_after_an_extreme_one_is_unsure_to_the_model_and_refused(
        extracted, tmp_path):
    ops = tmp_path / "ops.json"
    ops.write_text(json.dumps(HUGE_THEN_FINITE))
    replay = subprocess.run([sys.executable, str(Path(__file__).parent / "fmi_fuzz.py"),
                             "--model", "MpcPrefilter", "--dir", str(extracted["MpcPrefilter"][1]),
                             "--ops", str(ops)], capture_output=True, text=True, timeout=120)
    lines = replay.stdout.splitlines()
    assert replay.returncode == 0 and lines[-1] == "no failure", replay.stdout + replay.stderr
    huge, last = lines[5], lines[len(HUGE_THEN_FINITE) - 1]
    assert "-> 0 (model: unsure" in huge                # 1e308: the model cannot know
    assert "-> 3 (model: unsure" in last                # a finite write after it: nor here
    assert "y1 = 1e+308" in last and "overflows" in last
