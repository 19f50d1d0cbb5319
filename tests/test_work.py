"""Every FMU call does bounded work (issue 22): the corners of each interface, counted.

Each FMU binary exports ``idobfuzzy_work``, the work units its instance has
spent (:mod:`components.runtime.work`). The tests drive the worst corners the
interfaces allow -- a full delay queue and a step across all of it, a step
needing more matrix-exponential squarings than the limit, extreme parameters
of the DMC design, the largest DMC problem -- and assert that each call stays
within :func:`~components.runtime.work.call_bound` of its FMU, by count,
never by clock; what needs more is refused, naming the input or parameter and
the limit, and the refusal changes nothing.
"""

from __future__ import annotations

import pytest

from components.runtime.work import (COST, MAX_CONTROL_HORIZON, MAX_HORIZON, MAX_PENDING,
                                     MAX_SETTLE, MAX_SQUARINGS, call_bound)

#: 1e8 work units are at most 0.1 s of the Python FMUs (components/runtime/work.py)
TENTH_OF_A_SECOND = 100_000_000


@pytest.fixture(params=["python", "native"])
def opener(request):
    """``open(model)``: an instantiated FMU of either set."""
    return request.getfixturevalue("open_fmu" if request.param == "python" else "open_native")


def _counted(o, call, *args):
    """``(status, work units)`` of one FMPy call on the session ``o``."""
    from fmi_helpers import status_of
    before = o.work()
    status = status_of(call, *args)
    return (status if isinstance(status, int) else 0), o.work() - before


def _fill_queue(o, name: str, parameters: dict, value_input: str):
    """Start ``name`` and change ``value_input`` at every step until the delay queue is full."""
    o.start(0.0, parameters)
    vr, h = [o.vr[value_input]], 0.01
    for k in range(MAX_PENDING):
        o.fmu.setReal(vr, [float(k + 1)])
        o.fmu.doStep(k * h, h)
    return vr, h, MAX_PENDING * h


# -- delayed LTI blocks: the queue and the matrix exponential ------------------------------
@pytest.mark.parametrize("name, parameters, value_input", [
    ("GrindingCircuit", {"g11_delay": 1e6}, "u1"),
    ("Idob", {"delay": 1e6, "sample_time": 0.0}, "u0"),
])
def test_a_full_delay_queue_refuses_one_more_switch_and_a_step_across_it_is_bounded(
        opener, name, parameters, value_input):
    o = opener(name)
    vr, h, t = _fill_queue(o, name, parameters, value_input)
    outputs = [v.variable.name for v in o.model_description.outputs]
    before = o.get(*outputs)
    o.fmu.setReal(vr, [-1.0])                 # switch number MAX_PENDING + 1
    status, work = _counted(o, o.fmu.doStep, t, h)
    assert status == 3 and work <= call_bound(name)
    assert f"delayed switch number {MAX_PENDING + 1}" in o.texts()[-1]
    assert f"limit {MAX_PENDING}" in o.texts()[-1]
    o.fmu.setReal(vr, [float(MAX_PENDING)])   # the last value again: no new switch
    assert o.get(*outputs) == before
    status, work = _counted(o, o.fmu.doStep, t, 2e6)     # crosses every queued switch
    assert status == 0
    assert MAX_PENDING * COST["interval"] <= work <= call_bound(name)


def test_a_step_needing_more_squarings_than_the_limit_is_refused_and_changes_nothing(opener):
    o = opener("GrindingCircuit")
    o.start(0.0, {"g11_T1": 1e-15, "g11_T2": 0.0})     # ||A|| = 1e15: 48 squarings over 1 s
    o.fmu.setReal([o.vr["u1"]], [1.0])
    status, work = _counted(o, o.fmu.doStep, 0.0, 1e10)
    assert status == 3 and work <= call_bound("GrindingCircuit")
    assert f"more than the limit of {MAX_SQUARINGS}" in o.texts()[-1]
    assert _counted(o, o.fmu.doStep, 0.0, 1.0)[0] == 0   # the same instance steps on


@pytest.mark.parametrize("name, parameters, inputs", [
    ("FuzzyPrefilter", {"GE": 1e308, "GCE": 1e308, "GU": 1e-300, "sample_time": 0.0},
     {"r": 1e300, "y": -1e300}),
    ("Excitation", {"n1_noise_std": 1.0, "n1_noise_period": 5e-324,
                    "r1_sine_frequency": 1e308}, {}),
])
def test_blocks_without_bounded_loops_spend_no_counted_work_at_their_corners(
        opener, name, parameters, inputs):
    """Their calls have fixed-size loops only (9 rules, 8 channels): a huge time or
    gain is one more evaluation, never a catch-up loop."""
    o = opener(name)
    o.start(0.0, parameters)
    for key, value in inputs.items():
        o.fmu.setReal([o.vr[key]], [value])
    status, work = _counted(o, o.fmu.doStep, 0.0, 1e300)
    outputs = [o.vr[v.variable.name] for v in o.model_description.outputs]
    read, read_work = _counted(o, o.fmu.getReal, outputs)   # at t = 1e300: computed or refused
    assert status == 0 and read in (0, 3)
    assert call_bound(name) == 0 and work == read_work == o.work() == 0


# -- the DMC design and sample (the Python MpcPrefilter) ------------------------------------
@pytest.mark.parametrize("sequence, parameters", [
    # the MpcPrefilter fuzz failures on main (tests/fmi_fuzz.py, seed 1)
    (196, {"wu1": 4.933905765825458, "g21_delay": 6.292326610891656, "g11_zero": 1e308,
           "g12_K": 0.05160958361385934, "wu2": 7.738357387789663, "g22_T1": 2.234264522183073,
           "g11_delay": 5e-324}),
    (481, {"g12_zero": -1e308, "g11_delay": 5e-324, "g22_T2": 3.031353748009723}),
])
def test_mpc_refuses_the_fuzzers_parameter_sets_within_a_tenth_of_a_second_of_work(
        open_fmu, sequence, parameters):
    o = open_fmu("MpcPrefilter")
    o.fmu.setupExperiment(startTime=0.0)
    for key, value in parameters.items():
        o.set_one(key, value)
    o.fmu.enterInitializationMode()
    status, work = _counted(o, o.fmu.exitInitializationMode)
    assert status == 3, sequence
    assert "A'WY A + WU non-finite" in o.texts()[-1]
    assert work <= TENTH_OF_A_SECOND


def test_mpc_settling_horizon_beyond_its_limit_is_refused_before_stepping(open_fmu):
    o = open_fmu("MpcPrefilter")
    o.fmu.setupExperiment(startTime=0.0)
    o.set_one("g22_T1", 1e6)                 # settles after about 2.8e7 s
    o.fmu.enterInitializationMode()
    status, work = _counted(o, o.fmu.exitInitializationMode)
    assert status == 3
    assert f"more than {MAX_SETTLE} samples" in o.texts()[-1] and "g22" in o.texts()[-1]
    assert work < COST["response_sample"]     # not one sample of a step response


def test_the_largest_mpc_problem_with_limits_stays_within_its_bound(open_fmu):
    o = open_fmu("MpcPrefilter")
    status, design = _counted(o, o.start, 0.0, {"Np": MAX_HORIZON, "Nc": MAX_CONTROL_HORIZON,
                                                "du_max": 0.01, "u_min": -0.05, "u_max": 0.05})
    assert status == 0
    n = 2 * MAX_CONTROL_HORIZON
    status, sample = _counted(o, o.fmu.setReal, [o.vr["r1"], o.vr["r2"]], [1.0, -1.0])
    assert status == 0 and design + sample <= call_bound("MpcPrefilter")
    assert sample >= 100 * n * n * COST["qp_iteration"]  # the QP's iterations were counted
    status, step = _counted(o, o.fmu.doStep, 0.0, 5.0)   # the sample evaluated at the write
    assert status == 0 and step < sample


def test_a_refused_design_is_not_computed_again_for_the_same_parameters(open_fmu):
    o = open_fmu("MpcPrefilter")
    o.fmu.setupExperiment(startTime=0.0)
    o.set_one("g11_zero", 1e308)
    o.fmu.enterInitializationMode()
    first, work = _counted(o, o.fmu.exitInitializationMode)
    again, again_work = _counted(o, o.fmu.getReal, [o.vr["u01"]])
    assert first == again == 3 and work > 0 and again_work == 0
    assert o.texts()[-1] == o.texts()[-2]                      # the same reason, named
    o.set_one("g11_zero", -2.2)                                # new parameters: designed
    status, work = _counted(o, o.fmu.exitInitializationMode)
    assert status == 0 and work > 0


def test_the_docs_table_states_the_bounds_of_the_code():
    from pathlib import Path

    from components.runtime import work
    text = (Path(__file__).resolve().parents[1] / "docs" / "work-bounds.md").read_text()
    for name in [n for n in work.__all__ if n.startswith("MAX_")]:
        assert f"`{name}` = {getattr(work, name):,}".replace(",", " ") in text, name
    for model in ("GrindingCircuit", "Idob", "MpcPrefilter"):
        mantissa, exponent = f"{call_bound(model):.2g}".split("e+")
        assert f"| {model} | {mantissa}e{int(exponent)} units" in text, model
