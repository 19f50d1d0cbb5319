"""Fault injection: kill a scenario run at seeded random moments and check what is left.

After SIGKILL at any moment every CSV, SSP and JSON under the results folder
is complete or absent, and the scenario folder holds exactly one run (the
previous one or the new one). After SIGINT the run stops with
"interrupted", the completed cases' files stay, and no temporary folder is
left behind: after a case is seen, and at seeded random moments.

The random-moment runs take the native FMUs: what is tested is the files, and a
native run spends more of its time writing them. A complete run is watched first to
measure its three phases: the start-up (until its run folder ``.faults.run-<pid>_*``
appears), the cases (written into that folder until it is published as ``faults/``),
and the publish and exit. Each moment is drawn in one phase, as a seeded random
fraction of that phase's measured length counted from when the run is seen to enter
it, so the moments land in every phase whatever the speed of the machine, and a few
runs cover them all (each costs the CPU of a run up to its moment, most of it the
start-up). Every property holds at any moment: a moment that a busy machine moves
into a neighbouring phase only moves the coverage. The runs simulate 100 s per
case: no property depends on the length.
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
                    Experiment(100.0, events={1: 10.0, 2: 10.0}))

sys.exit(scenario_main(build, ["--out", sys.argv[1], "--fmus", sys.argv[2]]))
"""
ALL = {f"case{k}" for k in range(4)}


def _interruptible() -> None:
    """In the child before exec: SIGINT back to its default action, so the child's Python
    raises KeyboardInterrupt. A shell without job control starts its background jobs with
    SIGINT ignored, and an ignored SIGINT is inherited: the test suite started that way
    (`bash .ci/run &`) would otherwise send Ctrl-C to runs that cannot hear it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(out: Path, fmus: Path, tmp: Path, cases: int = 4) -> subprocess.Popen:
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-c", SCRIPT, str(out), str(fmus), str(cases)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_interruptible)


def _check_whole(out: Path) -> set[str]:
    """Every result file parses completely; the scenario folder is one run. Its cases."""
    rows = {}
    for path in out.rglob("*"):
        if path.suffix == ".csv":
            rows[path] = len(read_csv(path))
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
        assert rows[folder / f"{key}.csv"] == summary["cases"][key]["rows"]
    return files


def _has_run_folder(process: subprocess.Popen, out: Path) -> bool:
    """Whether the run folder of ``process`` (``.faults.run-<pid>_*``) is in ``out``."""
    try:
        names = os.listdir(out)
    except FileNotFoundError:
        return False
    return any(name.startswith(f".faults.run-{process.pid}_") for name in names)


def _wait(condition, process: subprocess.Popen) -> None:
    """Until ``condition()`` holds or ``process`` has ended (polled every 2 ms)."""
    deadline = time.monotonic() + 60
    while not condition() and process.poll() is None:
        assert time.monotonic() < deadline, "the run was stuck for 60 s"
        time.sleep(0.002)


def _complete_run(out: Path, fmus: Path, tmp: Path) -> tuple[float, float, float]:
    """A complete run into ``out``, watched: the ends of its start-up, of its cases and of
    the process, in seconds from its start."""
    started = time.monotonic()
    process = _start(out, fmus, tmp)
    _wait(lambda: _has_run_folder(process, out), process)
    cases = time.monotonic() - started
    _wait(lambda: not _has_run_folder(process, out), process)
    published = time.monotonic() - started
    assert process.wait(timeout=120) == 0, process.stderr.read()
    ended = time.monotonic() - started
    assert _check_whole(out) == ALL
    return cases, published, ended


def _moments(seed: int, spread: int) -> list[tuple[str, float]]:
    """(phase, fraction of it): one in the start-up, ``spread`` over the cases (one in each
    ``1/spread`` of them) and one after the publish, drawn from ``seed``.

    The start-up moment is in the project's imports, after Python's own initialisation
    (its first tenth or so: a Ctrl-C in ``import site`` is a fatal Python error, status 1).
    """
    rng = np.random.default_rng(seed)
    return ([("start-up", float(rng.uniform(0.4, 0.9)))]
            + [("cases", float((k + rng.uniform()) / spread)) for k in range(spread)]
            + [("publish and exit", float(rng.uniform(0.0, 0.9)))])


def _signal_at(phase: str, fraction: float, phases: tuple[float, float, float],
               out: Path, fmus: Path, tmp: Path, signum: int) -> subprocess.Popen:
    """Start a run into ``out`` and send it ``signum`` ``fraction`` into its ``phase``
    (by the lengths in ``phases``, counted from when the run is seen to enter it)."""
    cases, published, ended = phases
    process = _start(out, fmus, tmp)
    if phase == "start-up":
        time.sleep(fraction * cases)
    else:
        _wait(lambda: _has_run_folder(process, out), process)
        if phase == "cases":
            time.sleep(fraction * (published - cases))
        else:
            _wait(lambda: not _has_run_folder(process, out), process)
            time.sleep(fraction * (ended - published))
    process.send_signal(signum)          # nothing if it has ended
    return process


@pytest.mark.slow
def test_sigkill_at_random_moments_leaves_whole_files_and_one_run(native_dir, tmp_path):
    """SIGKILL in the start-up, at four moments spread over the cases, after the publish."""
    fmu_dir = native_dir
    out, tmp = tmp_path / "results", tmp_path / "tmp"
    tmp.mkdir()
    phases = _complete_run(out, fmu_dir, tmp)
    reference = (out / "faults" / "case2.csv").read_bytes()
    killed_in_the_cases = 0
    for phase, fraction in _moments(2026, 4):
        process = _signal_at(phase, fraction, phases, out, fmu_dir, tmp, signal.SIGKILL)
        process.wait(timeout=60)
        killed_in_the_cases += _has_run_folder(process, out)    # its run folder is left
        cases = _check_whole(out)
        assert cases in (set(), ALL), (phase, fraction)
        if cases:      # the previous complete run, or the new complete one: the same numbers
            assert (out / "faults" / "case2.csv").read_bytes() == reference, (phase, fraction)
    assert killed_in_the_cases, "no kill came while the cases were written"
    # the next start removes what the killed runs left
    last = _start(out, fmu_dir, tmp)
    assert last.wait(timeout=120) == 0, last.stderr.read()
    assert not [p for p in out.iterdir() if p.name.startswith(".faults.")]
    assert not list(tmp.glob("idobfuzzy_master_*"))
    assert _check_whole(out) == ALL
    assert (out / "faults" / "case2.csv").read_bytes() == reference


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
    """Ctrl-C anywhere: in the start-up (Python dies of the signal), in the first and in
    the second half of the cases (130), or after the publish."""
    fmu_dir = native_dir
    out, tmp = tmp_path / "results", tmp_path / "tmp"
    tmp.mkdir()
    phases = _complete_run(tmp_path / "timing", fmu_dir, tmp)
    outcomes = []
    for phase, fraction in _moments(2027, 2):
        moment = (phase, fraction)
        process = _signal_at(phase, fraction, phases, out, fmu_dir, tmp, signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
        outcomes.append(process.returncode)
        assert process.returncode in (0, 130, -signal.SIGINT), (moment, stdout, stderr)
        cases = _check_whole(out)      # every file whole, every CSV listed
        if process.returncode == 130 and cases:
            # marked interrupted, unless the interrupt came after the complete run was published
            summary = json.loads((out / "faults" / "metrics.json").read_text())
            assert summary["interrupted"] or cases == ALL, moment
        assert not [p for p in out.iterdir() if p.name.startswith(".faults.")] \
            if out.exists() else True, moment
        assert not list(tmp.glob("idobfuzzy_master_*")), (moment, cases)
    assert 130 in outcomes, outcomes       # at least one interrupt came during a run
