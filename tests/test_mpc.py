"""MpcPrefilter (DESIGN 6b): model, horizon, closed form, prediction, limits, FMU, host contract."""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from fmpy.fmi2 import fmi2Error
from scipy.optimize import lsq_linear

from components.runtime import mpc, mpc_design
from components.runtime.plant import NOMINAL, REAL, ElementParameters, GrindingCircuit
from components.system import COMPONENTS
from conftest import sopdt_step
from fmi_helpers import check_state_round_trip, status_of

T = 5.0
R = (1.0, 0.5)        # a set-point step: y1 (particle size) and y2 (circulating load)


def analytic_S(elements, sample_time, count):
    """S(l), l = 0..count, from the partial-fraction formula of conftest (not DelayedLTI)."""
    t = np.arange(count + 1) * sample_time
    S = np.empty((count + 1, 2, 2))
    for i in range(2):
        for j in range(2):
            S[:, i, j] = sopdt_step(elements[f"g{i + 1}{j + 1}"], t)
    return S


def closed_form_plan(S, error, Np, Nc, wy=(2.0, 2.0), wu=(4.0, 4.0)):
    """dU from the normal equations, the dynamic matrix built element by element."""
    A = np.zeros((2 * Np, 2 * Nc))
    for j in range(1, Np + 1):
        for m in range(min(j, Nc)):
            A[2 * j - 2:2 * j, 2 * m:2 * m + 2] = S[j - m]
    WY, WU = np.diag(np.tile(wy, Np)), np.diag(np.tile(wu, Nc))
    return np.linalg.solve(A.T @ WY @ A + WU, A.T @ WY @ error), A


def loop(block, plant, H, steps, r_of_t, d_out_of_t=lambda t: (0.0, 0.0), t0=0.0):
    """MPC -> plant directly; rows (t, y1, y2, u01, u02) at every communication point."""
    rows = []
    for k in range(steps):
        t = t0 + k * H
        d = d_out_of_t(t)
        y = plant.evaluate([0.0, 0.0, 0.0, 0.0, d[0], d[1], 0.0, 0.0])
        inputs = [*r_of_t(t), y[2], y[3]]
        u = block.evaluate(inputs)
        block.do_step(t, H, inputs)
        plant.do_step(t, H, [u[0], u[1], 0.0, 0.0, d[0], d[1], 0.0, 0.0])
        rows.append((t, y[0], y[1], u[0], u[1]))
    return np.array(rows)


# -- the model -------------------------------------------------------------------
@pytest.mark.parametrize("sample_time, delays", [(5.0, None), (0.7, (2.1, 0.7, 3.5, 0.0))])
def test_step_response_is_exact_at_every_sample(sample_time, delays):
    elements = dict(NOMINAL)
    if delays:     # delays that are multiples of T (g22 without delay), the rest are not
        elements = {n: ElementParameters(p.K, p.zero, p.T1, p.T2, d)
                    for (n, p), d in zip(elements.items(), delays)}
    design = mpc.design_mpc(elements, sample_time)
    count = design.S.shape[0] - 1
    assert np.max(np.abs(design.S - analytic_S(elements, sample_time, count))) < 1e-12


SETTLING_CASES = [*NOMINAL.values(), *REAL.values(),
                  ElementParameters(1.0, -30.0, 10.0, 10.0, 0.0),    # repeated lag, big RHP zero
                  ElementParameters(-2.0, 5.0, 0.0, 7.0, 3.3),       # one lag
                  ElementParameters(0.5, 80.0, 4.0, 9.0, 1.0),       # overshooting LHP zero
                  ElementParameters(3.0, 0.0, 0.0, 0.0, 12.2),       # pure delay
                  ElementParameters(0.0, 0.0, 50.0, 1.0, 0.0)]       # zero gain


@pytest.mark.parametrize("sample_time", [5.0, 0.37])
@pytest.mark.parametrize("p", SETTLING_CASES)
def test_settling_horizon_bounds_every_later_value(p, sample_time):
    N = mpc.settling_samples(p, sample_time)
    t = N * sample_time + np.linspace(0.0, 40.0 * max(p.T1, p.T2, 1.0), 40001)
    deviation = np.abs(sopdt_step(p, t) - p.K)
    assert np.all(deviation <= 1e-12 * abs(p.K) + 4e-16 * max(1.0, abs(p.K)))
    if p.T1 + p.T2 > 0 and p.K != 0:        # and it is no longer than it needs to be
        assert N * sample_time < p.delay + 40 * max(p.T1, p.T2) + 2 * sample_time


def test_the_nominal_design_has_the_seed_horizons():
    d = mpc.Mpc.from_parameters().design
    assert (d.sample_time, d.Np, d.Nc, d.wy, d.wu) == (5.0, 60, 20, (2.0, 2.0), (4.0, 4.0))
    assert d.elements == NOMINAL and d.settle == 127     # g11: 8.5 + 21 * 20 s ~ 127 T
    assert d.A.shape == (120, 40) and d.gain.shape == (2, 120)


# -- (a) the first move is the closed form ----------------------------------------
def test_first_move_is_the_independent_closed_form():
    block = mpc.Mpc.from_parameters()
    S = analytic_S(NOMINAL, T, 60)
    dU, _ = closed_form_plan(S, np.tile(R, 60), 60, 20)
    u0 = block.evaluate([*R, 0.0, 0.0])
    assert np.max(np.abs(np.array(u0) - dU[:2])) < 1e-10
    moves, _ = block.plan([*R, 0.0, 0.0])
    assert np.max(np.abs(moves.ravel() - dU)) < 1e-10
    assert np.max(np.abs(block.design.gain @ np.tile(R, 60) - dU[:2])) < 1e-10


# -- (b) the prediction is the simulated plant ------------------------------------
def simulate_plan(plant, moves, u_start, Np, H, t0):
    """Plant outputs at t0 + j T, j = 1..Np, with the planned moves at the sample instants."""
    per_sample = int(round(T / H))
    u = np.array(u_start, dtype=float)
    outputs = []
    for j in range(Np):
        if j < len(moves):
            u = u + moves[j]
        for s in range(per_sample):
            plant.do_step(t0 + (j * per_sample + s) * H, H, [u[0], u[1]] + [0.0] * 6)
        outputs.append(plant.evaluate([0.0] * 8)[:2])
    return np.array(outputs)


def test_prediction_at_the_start_is_the_simulated_nominal_plant():
    block = mpc.Mpc.from_parameters()
    moves, predicted = block.plan([*R, 0.0, 0.0])
    simulated = simulate_plan(GrindingCircuit(NOMINAL), moves, (0.0, 0.0), 60, 1.0, 0.0)
    assert np.max(np.abs(predicted - simulated)) < 1e-10
    assert np.ptp(simulated) > 0.5 and np.any(moves[1:] != 0.0)


def test_prediction_mid_run_uses_every_past_move():
    # 200 samples (> N = 127: the ring buffer wraps), set points that keep moving and a
    # constant output disturbance from t = 100: at the fork the DMC prediction must be
    # what the plant does under the plan, to the last sample of the horizon
    block, plant = mpc.Mpc.from_parameters(), GrindingCircuit(NOMINAL)
    changes = [(0.0, (1.0, 0.5)), (150.0, (-0.5, 1.0)), (420.0, (0.3, -0.8)),
               (700.0, (0.0, 0.0)), (905.0, (0.6, 0.2)), (985.0, (-0.2, 0.4))]

    def r_of_t(t):
        return [v for s, v in changes if t >= s][-1]
    def d_out(t):
        return (0.05, -0.1) if t >= 100.0 else (0.0, 0.0)
    loop(block, plant, 1.0, 1000, r_of_t, d_out)
    y = plant.evaluate([0, 0, 0, 0, 0.05, -0.1, 0, 0])
    assert np.max(np.abs(block.past_moves()[-20:])) > 1e-6       # old moves still matter
    moves, predicted = block.plan([*r_of_t(1000.0), y[2], y[3]])
    fork = GrindingCircuit(NOMINAL)
    fork.from_state(plant.to_state())
    simulated = simulate_plan(fork, moves, block.u0, 60, 1.0, 1000.0) + np.array([0.05, -0.1])
    assert np.max(np.abs(predicted - simulated)) < 1e-10


# -- (c) offset-free tracking on the real plant ------------------------------------
@pytest.mark.parametrize("H", [0.5, 1.0])
def test_offset_free_tracking_on_the_real_plant(H):
    rows = loop(mpc.Mpc.from_parameters(), GrindingCircuit(REAL), H, int(round(1500 / H)),
                lambda t: R)
    assert np.max(np.abs(rows[-1, 1:3] - R)) < 1e-6
    assert np.max(np.abs(rows[:, 1:3] - R)) > 0.4        # it started away from the set point


# -- (d) limits --------------------------------------------------------------------
def least_squares(design):
    """The cost J as ||M x - b||^2 for x = dU, with b for the error R - Y0 = tile(R)."""
    wy, wu = np.sqrt(np.tile(design.wy, design.Np)), np.sqrt(np.tile(design.wu, design.Nc))
    M = np.vstack([wy[:, None] * design.A, np.diag(wu)])
    return M, np.concatenate([wy * np.tile(R, design.Np), np.zeros(2 * design.Nc)])


def test_rate_limited_qp_is_the_bounded_least_squares_solution():
    block = mpc.Mpc.from_parameters({"du_max": 0.05})
    moves, _ = block.plan([*R, 0.0, 0.0])
    M, b = least_squares(block.design)
    reference = lsq_linear(M, b, bounds=(-0.05, 0.05), method="bvls", tol=1e-15).x
    assert np.max(np.abs(moves.ravel() - reference)) < 1e-10
    assert np.max(np.abs(moves)) <= 0.05 + 1e-12 and np.sum(np.abs(moves) > 0.05 - 1e-9) > 0


def test_level_limited_qp_is_the_bounded_least_squares_solution():
    block = mpc.Mpc.from_parameters({"u_min": -1.0, "u_max": 1.0})
    moves, _ = block.plan([*R, 0.0, 0.0])
    M, b = least_squares(block.design)
    C = np.kron(np.tril(np.ones((20, 20))), np.eye(2))       # dU -> u0 - u0(k-1)
    levels = lsq_linear(M @ np.linalg.inv(C), b, bounds=(-1.0, 1.0), method="bvls",
                        tol=1e-15).x
    assert np.max(np.abs(np.cumsum(moves, axis=0).ravel() - levels)) < 1e-10
    assert np.max(np.abs(levels)) > 1.0 - 1e-9            # the limit is active


def test_closed_loop_with_limits_keeps_them_at_every_sample():
    limits = {"u_min": -0.5, "u_max": 2.0, "du_max": 0.3}
    rows = loop(mpc.Mpc.from_parameters(limits), GrindingCircuit(REAL), 1.0, 600, lambda t: R)
    u, moves = rows[:, 3:], np.abs(np.diff(rows[:, 3:], axis=0))
    # u0(k) = u0(k-1) + du with |du| <= du_max: the difference of the rounded u0 is within an ulp
    assert u.min() >= -0.5 and u.max() <= 2.0 and moves.max() <= 0.3 * (1 + 2**-52)
    assert (u.min(), u.max(), moves.max()) == pytest.approx((-0.5, 2.0, 0.3), abs=1e-12)


def test_inactive_limits_give_the_unconstrained_moves():
    free = mpc.Mpc.from_parameters()
    bounded = mpc.Mpc.from_parameters({"u_min": -100.0, "u_max": 100.0, "du_max": 50.0})
    assert bounded._limits[3] is not None                       # the QP path runs
    rows_free = loop(free, GrindingCircuit(REAL), 1.0, 300, lambda t: R)
    rows_bounded = loop(bounded, GrindingCircuit(REAL), 1.0, 300, lambda t: R)
    assert np.max(np.abs(rows_free - rows_bounded)) < 1e-10
    assert np.max(np.abs(free.plan([*R, 0.3, 0.1])[0] - bounded.plan([*R, 0.3, 0.1])[0])) < 1e-10


def test_an_unreachable_bound_is_approached_at_the_rate_limit():
    block = mpc.Mpc.from_parameters({"u_min": 0.5, "u_max": 3.0, "du_max": 0.1})
    u = [block.evaluate([0.0, 0.0, 0.0, 0.0])]
    for k in range(6):
        block.do_step(k * T, T, [0.0, 0.0, 0.0, 0.0])
        u.append(block.evaluate([0.0, 0.0, 0.0, 0.0]))
    assert np.allclose(np.array(u)[:5], [[0.1 * (k + 1)] * 2 for k in range(5)], atol=1e-15)
    assert min(min(v) for v in u[4:]) >= 0.5


def test_limits_without_daqp_name_the_package(monkeypatch):
    monkeypatch.setitem(sys.modules, "daqp", None)       # import daqp raises ImportError
    with pytest.raises(ValueError, match="package 'daqp'"):
        mpc.Mpc.from_parameters({"du_max": 1.0})
    mpc.Mpc.from_parameters()                            # no limit, no daqp needed


# -- parameters, tuning, state ---------------------------------------------------------
@pytest.mark.parametrize("parameters, named", [
    ({"Nc": 30, "Np": 20}, "Nc = 30 must be <= Np = 20"),
    ({"Np": 0}, "Np must be in [1, 500]"),
    ({"wy1": -1.0}, "wy1 must be finite and >= 0"),
    ({"wu2": -0.1}, "wu2 must be finite and >= 0"),
    ({"sample_time": 0.0}, "sample_time must be finite and > 0"),
    ({"wu1": 0.0, "wu2": 0.0, "Np": 2, "Nc": 2}, "singular"),
    ({"g11_T1": -1.0}, "g11_T1 must be >= 0"),
    ({"g21_T2": 5e-324}, "g21_T2 = 5e-324"),
    ({"g12_K": 1e300}, "non-finite (the largest step response is g12's)"),
    ({"g11_zero": 1e308}, "non-finite (the largest step response is g11's)"),
    ({"wy2": 1e308}, "wy2 = 1e+308"),
    ({"g11_T1": 1e6}, "g11: the model settles only after"),
    ({"du_max": 0.0}, "du_max must be finite and > 0"),
    ({"u_min": 1.0, "u_max": 0.0}, "u_min must be <= u_max"),
])
def test_invalid_parameters_are_refused_by_name(parameters, named):
    with pytest.raises(ValueError) as info:
        mpc.Mpc.from_parameters(parameters)
    assert named in str(info.value)


def test_only_the_limits_are_tunable():
    block = mpc.Mpc.from_parameters()
    with pytest.raises(ValueError, match=r"\['wy1'\] are fixed"):
        block.tune({"wy1": 1.0})
    with pytest.raises(ValueError, match="u_min must be <= u_max"):
        block.tune({"u_min": 2.0, "u_max": 1.0})
    block.tune({"u_max": 0.1})
    assert block.evaluate([*R, 0.0, 0.0])[1] == 0.1


def test_state_round_trip_and_refused_states():
    block = mpc.Mpc.from_parameters({"du_max": 0.4})
    loop(block, GrindingCircuit(REAL), 1.0, 700, lambda t: R)
    state = json.loads(json.dumps(block.to_state()))
    ahead = loop(block, GrindingCircuit(REAL), 1.0, 50, lambda t: (0.2, 0.1), t0=700.0)
    copy = mpc.Mpc.from_parameters({"du_max": 0.4})
    copy.from_state(state)
    again = loop(copy, GrindingCircuit(REAL), 1.0, 50, lambda t: (0.2, 0.1), t0=700.0)
    assert np.array_equal(ahead, again)
    for path, value, named in (("past_moves", [[0.0, 0.0]], "list of 127 moves"),
                               ("u0", [0.0, math.nan], "mpc.u0[1] must be finite"),
                               ("limits", [1.0, 0.0, 1.0], "u_min must be <= u_max"),
                               ("time", "now", "mpc.time must be a number"),
                               ("clock", {"next_index": -1}, "next_index = -1")):
        broken = {**state, path: value}
        with pytest.raises(ValueError, match=named.replace("[", r"\[").replace("]", r"\]")):
            copy.from_state(broken)
    bad = json.loads(json.dumps(state))
    bad["past_moves"][40][1] = "x"
    with pytest.raises(ValueError, match=r"mpc.past_moves\[40\]\[1\] must be a number"):
        copy.from_state(bad)
    with pytest.raises(ValueError, match="has no entry 'clock'"):
        copy.from_state({k: v for k, v in state.items() if k != "clock"})
    huge = json.loads(json.dumps(state))
    huge["past_moves"][0][0] = 1e308        # finite, but its free response is not
    with pytest.raises(ValueError, match="mpc.past_moves: the free response they predict "
                                         "overflows"):
        copy.from_state(huge)
    huge["past_moves"][0][0] = 1e300        # 2 max|S| sum|du| finite: loads
    mpc.Mpc.from_parameters({"du_max": 0.4}).from_state(huge)
    assert np.array_equal(copy.to_state()["past_moves"], block.to_state()["past_moves"])


def test_a_refused_step_changes_nothing():
    block = mpc.Mpc.from_parameters()
    loop(block, GrindingCircuit(REAL), 1.0, 14, lambda t: R)            # t = 14, not a sample
    bad = [-1.5e308, 0.0, 1.5e308, 0.0]                                   # r1 - y1 overflows
    assert block.evaluate(bad) == block.u0                                # held: not a sample
    block.do_step(14.0, 1.0, bad)                                         # held, accepted
    before = json.dumps(block.to_state())
    with pytest.raises(ValueError, match=r"r1 = -1.5e\+308.*non-finite"):
        block.do_step(15.0, 1.0, bad)
    assert json.dumps(block.to_state()) == before



@pytest.mark.parametrize("y1, accepted", [(1e300, True), (1e306, True), (1e308, False)])
def test_every_state_a_step_makes_is_one_it_restores(y1, accepted):
    """A sample whose moves would make the free response overflow is refused (nothing
    changes), so from_state's past-move bound never refuses a state the block made."""
    block = mpc.Mpc.from_parameters()
    before = json.dumps(block.to_state())
    if not accepted:
        with pytest.raises(ValueError, match=r"y1 = 1e\+308.*make moves whose free response "
                                             r"overflows"):
            block.do_step(0.0, 1.0, [0.0, 0.0, y1, 0.0])
        assert json.dumps(block.to_state()) == before
        return
    block.do_step(0.0, 1.0, [0.0, 0.0, y1, 0.0])
    state = json.loads(json.dumps(block.to_state()))
    copy = mpc.Mpc.from_parameters()
    copy.from_state(state)
    assert json.dumps(copy.to_state()) == json.dumps(state)


# -- (e), (f) the FMU ----------------------------------------------------------------
NAME = "MpcPrefilter"
ITF = COMPONENTS[NAME]


def test_fmu_is_valid_and_is_the_design(fmu_dir, extracted):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(fmu_dir / f"{NAME}.fmu")) == []
    md = read_model_description(str(extracted[NAME][0]))
    variables = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["r1", "r2", "y1", "y2"]
    assert {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs} == \
        {"u01": {"r1", "r2", "y1", "y2"}, "u02": {"r1", "r2", "y1", "y2"}}
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert parameters == {"sample_time", "Np", "Nc", "wy1", "wy2", "wu1", "wu2", "u_min",
                          "u_max", "du_max"} | {f"{g}_{f}" for g in NOMINAL
                                                for f in ("K", "zero", "T1", "T2", "delay")} \
        | {f"{g}_{part}[{i}]" for g in NOMINAL for part in ("num", "den") for i in range(1, 10)}
    assert float(variables["g22_den[9]"].start) == 0.0       # the section 5 form by default
    assert (variables["Np"].type, float(variables["Np"].min), float(variables["Np"].max)) == \
        ("Integer", 1, 500)
    assert float(variables["g11_K"].start) == NOMINAL["g11"].K
    assert float(variables["wu1"].start) == 4.0 and int(variables["Nc"].start) == 20


def random_inputs(seed, steps):
    rng = np.random.default_rng(seed)
    table = rng.normal(scale=0.2, size=(steps, 4))
    for k in range(1, steps):
        if rng.integers(0, 3) == 0:
            table[k] = table[k - 1]
    return table


@pytest.mark.parametrize("H, parameters", [
    (1.0, {}),
    (0.7, {"sample_time": 2.0, "Np": 30, "Nc": 5, "u_min": -0.5, "u_max": 0.5,
           "du_max": 0.2, "start": 5.0}),
    (0.37, {"wy1": 1.0, "wu2": 0.5, "g11_delay": 9.0, "g22_zero": -4.0}),
])
def test_fmu_reproduces_its_core_block(open_fmu, H, parameters):
    parameters = dict(parameters)
    start = parameters.pop("start", 0.0)
    steps, inputs = 300, random_inputs(3, 300)
    o = open_fmu(NAME)
    o.start(start, parameters)
    block = mpc.Mpc.from_parameters(parameters, start)
    from_fmu, from_core = [], []
    for k in range(steps):
        t = start + k * H
        o.set(**dict(zip(ITF.input_names, inputs[k])))
        from_fmu.append(o.get("u01", "u02"))
        o.fmu.doStep(t, H)
        from_core.append(block.evaluate(inputs[k]))
        block.do_step(t, H, inputs[k])
    assert np.max(np.abs(np.array(from_fmu) - np.array(from_core))) <= 1e-12
    assert np.ptp(from_fmu) > 0.0


def fmu_state(o) -> dict:
    state = o.fmu.getFMUstate()
    text = o.fmu.serializeFMUstate(state).decode()
    o.fmu.freeFMUstate(state)
    return json.loads(text)


def test_fmu_refused_do_step_changes_nothing(open_fmu):
    refused, clean = open_fmu(NAME, "refused"), open_fmu(NAME, "clean")
    for o in (refused, clean):
        o.start(0.0)
        for k in range(4):
            o.set(r1=1.0, r2=0.5, y1=0.1 * k, y2=-0.05 * k)
            o.fmu.doStep(float(k), 1.0)
    refused.set(r1=-1.5e308, y1=1.5e308)         # between samples: held, accepted
    for o in (refused, clean):
        o.fmu.doStep(4.0, 1.0)
    before = fmu_state(refused)
    assert status_of(refused.fmu.doStep, 5.0, 1.0) == fmi2Error
    assert any("r1 = -1.5e+308" in m and "non-finite" in m for m in refused.texts(fmi2Error))
    assert fmu_state(refused) == before
    rows = {}
    for name, o in (("refused", refused), ("clean", clean)):
        rows[name] = []
        for k in range(5, 40):
            o.set(r1=1.0, r2=0.5, y1=0.2, y2=-0.1)
            rows[name].append(o.get("u01", "u02"))
            o.fmu.doStep(float(k), 1.0)
    assert rows["refused"] == rows["clean"] and rows["clean"][0] != [0.0, 0.0]


@pytest.mark.parametrize("path, value, named", [
    ("block.past_moves", [[0.0, 0.0]], "mpc.past_moves must be a list of 127 moves"),
    ("block.past_moves.3.1", "x", "mpc.past_moves[3][1] must be a number"),
    ("block.past_moves.0.0", "Infinity", "only finite numbers, not"),
    ("block.u0", [0.0], "mpc.u0 must have 2 entries"),
    ("block.limits", [1.0, 0.0, 1.0], "u_min must be <= u_max"),
    ("block.clock", KeyError, "has no entry 'clock'"),
    ("parameters.Nc", 2**31 - 1, "Nc must be in [1, 100]"),
    ("parameters.Np", 60.0, "parameter Np is a int"),
])
def test_fmu_corrupted_state_is_refused_naming_the_entry(open_fmu, path, value, named):
    o = open_fmu(NAME)
    o.start(0.0)
    for k in range(12):
        o.set(r1=1.0, r2=0.5, y1=0.02 * k, y2=0.01 * k)
        o.fmu.doStep(float(k), 1.0)
    before = o.get("u01", "u02")
    state = fmu_state(o)
    *parents, last = path.split(".")
    node = state
    for key in parents:
        node = node[int(key)] if isinstance(node, list) else node[key]
    last = int(last) if isinstance(node, list) else last
    if value is KeyError:
        del node[last]
        text = json.dumps(state)
    elif value == "Infinity":
        node[last] = 1234.5
        text = json.dumps(state).replace("1234.5", "Infinity")
    else:
        node[last] = value
        text = json.dumps(state)
    try:
        status = status_of(o.fmu.setFMUstate, o.fmu.deSerializeFMUstate(text.encode()))
    except Exception:   # noqa: BLE001 - FMPy raises FMICallException: refused at parse
        status = fmi2Error
    assert status == fmi2Error
    assert any(named in m for m in o.texts(fmi2Error)), o.texts(fmi2Error)[-1:]
    assert o.get("u01", "u02") == before
    o.fmu.doStep(12.0, 1.0)          # still usable


def test_fmu_refuses_nc_above_np_naming_it(open_fmu):
    o = open_fmu(NAME)
    o.fmu.setupExperiment(startTime=0.0)
    o.fmu.enterInitializationMode()
    o.set(Np=20, Nc=30)
    assert status_of(o.fmu.exitInitializationMode) == fmi2Error
    assert any("Nc = 30 must be <= Np = 20" in m for m in o.texts(fmi2Error)), o.texts()
    o.set(Nc=20)
    o.fmu.exitInitializationMode()     # fixed in initialization mode, then it runs
    o.fmu.doStep(0.0, 1.0)


def test_fmu_state_get_set_serialize_and_reset(open_fmu):
    inputs = random_inputs(5, 300)
    check_state_round_trip(open_fmu, NAME, lambda k: inputs[k], 1.0, {"du_max": 0.3},
                           ["u01", "u02"])


#: elements in coefficient form: (num, den, delay), with a complex pair, a RHP zero pair, a
#: gain of 0, a stiff pair of lags, a pure gain and a pole so fast that Phi underflows
RATIONAL_ELEMENTS = {
    "first order": ((2.0,), (10.0, 1.0), 3.0),
    "complex poles": ((1.0,), (4.0, 0.4, 1.0), 1.0),
    "RHP zero pair": ((40.0, -8.0, 2.0), (100.0, 80.0, 17.0, 1.0), 3.0),
    "gain 0": ((1.0, 0.0), (10.0, 1.0), 2.5),
    "stiff": ((1.0,), (0.5, 50.01, 1.0), 0.3),
    "pure gain": ((3.0,), (1.0,), 7.3),
    "fast pole, delay 2 T": ((1000.0,), (1.0, 1000.0), 10.0),    # |Phi|_F underflows to 0
}


@pytest.mark.parametrize("num, den, delay", RATIONAL_ELEMENTS.values(), ids=RATIONAL_ELEMENTS)
def test_the_settling_bound_of_an_element_in_coefficient_form_holds(num, den, delay):
    from components.runtime.lti import DelayedLTI
    from components.runtime.plant import RationalElement
    element = RationalElement(num, den, delay)
    bound = mpc_design.rational_settling_samples(element, 5.0)
    s = mpc.step_response(element, 5.0, 3 * bound + 50)
    block = DelayedLTI(num, den)
    x_inf = -np.linalg.solve(block.A, block.B) if block.n_states else np.zeros(0)
    gain = num[-1] / den[-1]
    scale = abs(gain) or float(np.linalg.norm(block.C) * np.linalg.norm(x_inf))
    late = np.abs(s - gain) > mpc.SETTLE_TOLERANCE * scale
    settled = int(np.nonzero(late)[0].max()) + 1 if late.any() else 0
    assert settled <= bound <= 3 * settled + 2      # it holds, and it is not far off


def test_an_element_in_coefficient_form_gives_the_section5_design():
    from components.runtime.plant import RationalElement, element_transfer_function
    section5 = mpc.design_mpc(NOMINAL)
    coefficients = mpc.design_mpc({name: RationalElement(*map(tuple, element_transfer_function(
        p)[:2]), p.delay) for name, p in NOMINAL.items()})
    assert coefficients.settle >= section5.settle
    assert np.max(np.abs(coefficients.gain - section5.gain)) <= 1e-12 * np.max(np.abs(
        section5.gain))
    rows = section5.S.shape[0]
    assert np.max(np.abs(coefficients.S[:rows] - section5.S)) <= 1e-12
