"""A Ctrl-C that Python loses still stops the run (components.interrupts).

CPython raises a signal's KeyboardInterrupt at the next bytecode, and a
``__del__`` (like a ctypes callback) only prints it as "Exception ignored".
Here the signal is raised inside such a ``__del__``: without the recorded stop
the run would go on to its end, as it once did in CI.
"""

from __future__ import annotations

import json
import signal
import sys

import pytest

import scenarios.api as api
from components.interrupts import raise_if_stopped, stop_on_signals
from components.plan import execute
from components.runtime.errors import SimulationInterrupted
from components.system import loop_parameters
from scenarios.runner import Case, Experiment


class _LosesTheSignal:
    def __init__(self, signum: int):
        self.signum = signum

    def __del__(self):
        signal.raise_signal(self.signum)    # its KeyboardInterrupt is "ignored" here


@pytest.fixture
def lost_signal(monkeypatch):
    """``lose(signum)``: deliver ``signum`` where Python swallows its KeyboardInterrupt;
    returns the exceptions Python reported as ignored."""
    ignored = []
    monkeypatch.setattr(sys, "unraisablehook", lambda report: ignored.append(report.exc_type))

    def lose(signum: int = signal.SIGINT) -> list:
        _LosesTheSignal(signum)             # made and dropped at once
        return ignored
    return lose


@pytest.mark.parametrize("signum, text", [(signal.SIGINT, ""), (signal.SIGTERM, "signal 15")],
                         ids=["SIGINT", "SIGTERM"])
def test_a_lost_stop_signal_is_raised_again_and_only_inside_the_block(lost_signal, signum, text):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with stop_on_signals():
        raise_if_stopped()                  # nothing came yet
        assert lost_signal(signum) == [KeyboardInterrupt]    # Python lost it
        with pytest.raises(KeyboardInterrupt) as stop:
            raise_if_stopped()
        assert str(stop.value) == text
    raise_if_stopped()                      # outside the block: forgotten
    assert {s: signal.getsignal(s) for s in before} == before


def test_the_executor_stops_at_the_point_after_a_lost_ctrl_c_and_keeps_its_rows(lost_signal):
    def propagate(k, t):
        if k == 3:
            lost_signal()

    with stop_on_signals(), pytest.raises(SimulationInterrupted) as stop:
        execute(10, 0.0, 0.5, ["x"], propagate, lambda row: None, lambda t, h: None)
    assert len(stop.value.results) == 4     # the points 0 .. 3
    assert str(stop.value) == "interrupted at t = 2.0"


def test_a_scenario_stops_after_the_case_where_ctrl_c_was_lost(lost_signal, monkeypatch,
                                                               tmp_path):
    run_case = api.run_case

    def losing_after_case0(case, *args, **kwargs):
        outcome = run_case(case, *args, **kwargs)
        if case.key == "case0":             # after its last point, in its writing
            lost_signal()
        return outcome
    monkeypatch.setattr(api, "run_case", losing_after_case0)
    cases = [Case(f"case{k}", f"case {k}", loop_parameters(alpha=(10.0,) * 2)) for k in range(3)]
    scenario = api.Scenario("lost", "a lost Ctrl-C", cases, Experiment(5.0))
    with stop_on_signals(), pytest.raises(KeyboardInterrupt):
        api.run_scenario(scenario, tmp_path, engine="reference", verbose=False)
    summary = json.loads((tmp_path / "lost" / "metrics.json").read_text())
    assert summary["interrupted"] == "interrupted"
    assert list(summary["cases"]) == ["case0"]
    assert summary["cases"]["case0"]["error"] is None
