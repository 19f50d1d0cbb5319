"""Fault injection: kill a scenario run at seeded random moments and check what is left.

After SIGKILL at any moment every CSV, SSP and JSON under the results folder
is complete or absent, and the scenario folder holds exactly one run (the
previous one or the new one). After SIGINT the run stops with
"interrupted", the completed cases' files stay, and no temporary folder is
left behind: after a case is seen, and at seeded random moments.

The runs take the native FMUs: what is tested is the files, and a native run
spends more of its time writing them. The random moments are spread over
the measured length of a complete run (start-up included), so they land in
every phase of it whatever the speed of the machine.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from components.results import read_csv

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = """
import sys
from pathlib import Path
from components.system import loop_parameters
from scenarios.api import Scenario, scenario_main
from scenarios.runner import Case, Experiment

def build():
    cases = [Case(f"case{k}", f"case {k}", loop_parameters(alpha=(10.0 + 5 * k,) * 2,
             excitation={"d_out1_step_amplitude": 0.1, "d_out1_step_time": 10.0}))
             for k in range(int(sys.argv[3]))]
    return Scenario("faults", "fault injection", cases,
                    Experiment(400.0, events={1: 10.0, 2: 10.0}))

sys.exit(scenario_main(build, ["--out", sys.argv[1], "--fmus", sys.argv[2]]))
"""


def _start(out: Path, fmus: Path, tmp: Path, cases: int = 4) -> subprocess.Popen:
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-c", SCRIPT, str(out), str(fmus), str(cases)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _check_whole(out: Path) -> set[str]:
    """Every result file parses completely; the scenario folder is one run. Its cases."""
    for path in out.rglob("*"):
        if path.suffix == ".csv":
            read_csv(path)
        elif path.suffix == ".ssp":
            with zipfile.ZipFile(path) as archive:
                assert archive.testzip() is None, path
        elif path.suffix == ".json":
            json.loads(path.read_text())
    folder = out / "faults"
    if not folder.exists():
        return set()
    summary = json.loads((folder / "metrics.json").read_text())
    files = {p.stem for p in folder.glob("*.csv")}
    assert files == set(summary["cases"]), (files, summary["cases"].keys())
    for key in files:
        rows = read_csv(folder / f"{key}.csv")
        assert len(rows) == summary["cases"][key]["rows"]
    return files


def _complete_run(out: Path, fmus: Path, tmp: Path) -> float:
    """A complete run into ``out``: its length in seconds."""
    started = time.monotonic()
    process = _start(out, fmus, tmp)
    assert process.wait(timeout=120) == 0, process.stderr.read()
    assert _check_whole(out) == {f"case{k}" for k in range(4)}
    return time.monotonic() - started


@pytest.mark.slow
def test_sigkill_at_random_moments_leaves_whole_files_and_one_run(native_dir, tmp_path):
    fmu_dir = native_dir
    out, tmp = tmp_path / "results", tmp_path / "tmp"
    tmp.mkdir()
    length = _complete_run(out, fmu_dir, tmp)
    reference = (out / "faults" / "case2.csv").read_bytes()
    rng = np.random.default_rng(2026)
    for delay in rng.uniform(0.1, 1.1, size=10) * length:
        process = _start(out, fmu_dir, tmp)
        time.sleep(float(delay))
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=60)
        cases = _check_whole(out)
        assert cases in (set(), {f"case{k}" for k in range(4)})
        if cases:      # the previous complete run, or the new complete one: the same numbers
            assert (out / "faults" / "case2.csv").read_bytes() == reference
    # the next start removes what the killed runs left
    last = _start(out, fmu_dir, tmp)
    assert last.wait(timeout=120) == 0, last.stderr.read()
    assert not [p for p in out.iterdir() if p.name.startswith(".faults.")]
    assert not list(tmp.glob("idobfuzzy_master_*"))
    assert _check_whole(out) == {f"case{k}" for k in range(4)}


@pytest.mark.slow
def test_sigint_stops_the_run_keeps_completed_cases_and_no_temp_folder(fmu_dir, tmp_path):
    out, tmp = tmp_path / "results", tmp_path / "tmp"
    tmp.mkdir()
    process = _start(out, fmu_dir, tmp, cases=8)    # six cases left to interrupt
    started, deadline = time.monotonic(), time.monotonic() + 60
    while not list(out.glob(".faults.run-*/case1.csv")) and time.monotonic() < deadline:
        assert process.poll() is None, f"the run ended before case1 was seen: " \
            f"{process.communicate()}"
        time.sleep(0.02)
    assert time.monotonic() < deadline, "case1 was not written within 60 s"
    assert process.poll() is None, "the run ended before the interrupt"
    seen = time.monotonic() - started
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, (f"case1 seen after {seen:.2f} s", stdout, stderr)
    assert "interrupted" in stderr
    summary = json.loads((out / "faults" / "metrics.json").read_text())
    assert summary["interrupted"]
    done = _check_whole(out)
    assert {"case0", "case1"} <= done and len(done) < 8
    assert not [p for p in out.iterdir() if p.name.startswith(".faults.")]
    assert not list(tmp.glob("idobfuzzy_master_*"))


@pytest.mark.slow
def test_sigint_at_random_moments_leaves_whole_files_and_no_temp_folder(native_dir, tmp_path):
    """Ctrl-C anywhere: before the run (Python dies of the signal), in it (130), or after."""
    fmu_dir = native_dir
    out, tmp = tmp_path / "results", tmp_path / "tmp"
    tmp.mkdir()
    length = _complete_run(tmp_path / "timing", fmu_dir, tmp)
    outcomes = []
    for delay in np.random.default_rng(2027).uniform(0.1, 1.0, size=6) * length:
        process = _start(out, fmu_dir, tmp)
        time.sleep(float(delay))
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
        outcomes.append(process.returncode)
        assert process.returncode in (0, 130, -signal.SIGINT), (delay, stdout, stderr)
        cases = _check_whole(out)      # every file whole, every CSV listed
        if process.returncode == 130 and cases:
            # marked interrupted, unless the interrupt came after the complete run was published
            summary = json.loads((out / "faults" / "metrics.json").read_text())
            assert summary["interrupted"] or cases == {f"case{k}" for k in range(4)}, delay
        assert not [p for p in out.iterdir() if p.name.startswith(".faults.")] \
            if out.exists() else True, delay
        assert not list(tmp.glob("idobfuzzy_master_*")), (delay, cases)
    assert 130 in outcomes, outcomes       # at least one interrupt came during a run
