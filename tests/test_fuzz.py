"""Seeded random FMI call sequences against the four FMUs (issue 9, see fmi_fuzz.py).

Per FMU ``--fuzz-sequences`` sequences (default 500, seed 1), split over
fork-server workers on all cores: no crash, no hang, no fmi2Fatal, no call
the validity model knows to be invalid answered with fmi2OK, no non-finite
output read with fmi2OK, and a refused call never changes a later result
(twin instances compared bit for bit). Run with ``-s`` to see the counts.
"""

from __future__ import annotations

import os

import pytest

from fmi_fuzz import MODELS, fuzz, report

SEED = 1


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_random_call_sequences(extracted, request, name):
    sequences = request.config.getoption("--fuzz-sequences")
    jobs = max(2, min(4, os.cpu_count() or 1))
    out = fuzz(name, extracted[name][1], seed=SEED, sequences=sequences, jobs=jobs,
               timeout=5.0, shrink=10.0)
    text = report(out)
    print(text)
    assert out["sequences"] == sequences
    assert out["failures"] == 0, "\n" + text
