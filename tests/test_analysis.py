"""Design analysis against frequency sweeps, simulation and co-simulation (issue: alpha bounds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from components.analysis.inner_loop import EXOGENOUS
from components.analysis.ise import predicted_ise
from components.analysis.mpc_loop import MpcLoopModel
from components.analysis.recommend import format_table, recommend_alpha
from components.analysis.robustness import robust_alpha_min, robust_norm
from components.analysis.sampled_loop import LoopModel, fuzzy_gradient, spectral_radius
from components.runtime.idob import Idob, design_idob
from components.analysis.discretise import zoh_discretise
from components.runtime.lti import DelayedLTI, realise
from components.runtime.plant import NOMINAL, REAL, element_transfer_function
from components.reference import simulate as reference


def independent_norm(name, alpha, w):
    """max |q Delta| with scipy's frequency responses (not the module's own)."""
    g_n, g = NOMINAL[name], REAL[name]
    d = design_idob(g_n.K, g_n.zero, g_n.T1, g_n.T2, g_n.delay, alpha)
    _, q = scipy.signal.freqs(d.fu_num, d.fu_den, w)
    responses = []
    for p in (g_n, g):
        num, den, delay = element_transfer_function(p)
        responses.append(scipy.signal.freqs(num, den, w)[1] * np.exp(-1j * w * delay))
    delta = responses[1] / responses[0] - 1.0
    return float(np.max(np.abs(q * delta)))


@pytest.mark.parametrize("name", ["g11", "g22"])
def test_siso_bound_holds_in_an_independent_frequency_sweep(name):
    bound = robust_alpha_min(NOMINAL[name], plants=[REAL[name]])
    w = np.logspace(-5, 3, 400001)
    assert independent_norm(name, bound * 1.002, w) < 1.0
    assert independent_norm(name, bound * 0.95, w) > 1.0
    assert robust_norm(NOMINAL[name], bound, plants=[REAL[name]]) == pytest.approx(1.0, abs=1e-4)


def single_loop(name, alpha, H=0.05, T=600.0, plant=None):
    """Real element with an Idob on the nominal one, u0 = 0, unit output step."""
    g_n = NOMINAL[name]
    p = plant or REAL[name]
    process = DelayedLTI(*element_transfer_function(p)[:2], p.delay)
    idob = Idob(design_idob(g_n.K, g_n.zero, g_n.T1, g_n.T2, g_n.delay, alpha))
    ys = []
    for k in range(int(round(T / H))):
        t = k * H
        y = process.output() + 1.0
        u, _ = idob.evaluate([0.0, y])
        idob.do_step(t, H, [0.0, y])
        process.set_input(u, t)
        process.advance(t, t + H)
        ys.append(y)
    return np.arange(len(ys)) * H, np.array(ys)


@pytest.mark.parametrize("name, stop", [("g11", 1000.0), ("g22", 400.0)])
def test_siso_bound_is_stable_in_simulation_of_the_single_loop(name, stop):
    """The bound is continuous-time: simulate with H well below alpha (H = 0.01 s).

    It decays: the envelope of the last 100 s is below a third of that of [300 s, 400 s),
    or at round-off (below 1e-9). g11 decays slowly (a factor of about 7.6 from
    [300 s, 400 s) to [900 s, 1000 s)) and runs 1000 s; g22 has cancelled the unit output
    step to round-off by 300 s (from 1.7 to below 1e-13: every mode the step excites has
    decayed; a 1000-s run stays at 3.7e-14 in every window from 400 s on), so its last
    window is [300 s, 400 s) of a 400-s run.
    """
    bound = robust_alpha_min(NOMINAL[name], plants=[REAL[name]])
    t, y = single_loop(name, 1.05 * bound, H=0.01, T=stop)

    def envelope(start):
        return np.max(np.abs(y[(t >= start) & (t < start + 100.0)]))
    late = envelope(stop - 100.0)
    assert late < envelope(300.0) / 3 or late < 1e-9  # it decays


@pytest.mark.parametrize("name, alpha", [("g11", 2.0), ("g11", 20.0), ("g22", 5.0), ("g22", 40.0)])
def test_predicted_ise_matches_the_simulated_nominal_loop(name, alpha):
    g = NOMINAL[name]
    predicted = predicted_ise(design_idob(g.K, g.zero, g.T1, g.T2, g.delay, alpha))
    t, y = single_loop(name, alpha, H=0.05, T=800.0, plant=g)
    simulated = float(np.trapezoid(y ** 2, t))
    assert simulated == pytest.approx(predicted, rel=0.02)
    # first order: theta + 2/z + alpha/2, each RHP zero costing 2/z
    assert predicted == pytest.approx(g.delay + 2 * abs(g.zero) + alpha / 2, rel=1e-9)


@pytest.mark.parametrize("delay, step", [(8.5, 0.1), (1.8, 0.37), (0.0, 0.3), (6.4, 1.3)])
def test_zoh_discretisation_matches_the_exact_block(delay, step):
    num, den, _ = element_transfer_function(REAL["g21"])
    A, B, C, _ = realise(num, den)
    phi, g_old, g_new, m = zoh_discretise(A, B, delay, step)
    block = DelayedLTI(num, den, delay)
    rng = np.random.default_rng(0)
    u = rng.normal(size=80)
    x = np.zeros(A.shape[0])
    for k in range(80):
        block.set_input(u[k], k * step)
        block.advance(k * step, (k + 1) * step)
        old = u[k - m - 1] if k - m - 1 >= 0 else 0.0
        new = u[k - m] if k - m >= 0 else 0.0
        x = phi @ x + g_old * old + g_new * new
        assert C @ x == pytest.approx(block.output(), abs=1e-12)


def test_fuzzy_pi_linearisation_is_zero_at_the_origin():
    assert fuzzy_gradient() == (0.0, 0.0)
    assert LoopModel((5.0, 5.0)).fuzzy is None


@pytest.mark.slow
def test_linear_loop_predicts_the_reference_simulator(fuzzy_predicted_alpha_min):
    """Idobs only (the fuzzy's small-signal part): spectral radius vs simulated growth.

    1000 s suffice: one grid step (1.25) either side of the bound the radius per 0.1 s
    step is 1.00049 or 0.99947, a factor of about 1.6 per 100 s, so in the last 200 s
    the growing run has reached about 0.5 (50 x the 1e-2 it must pass; 66 at 2000 s) and
    the decaying one about 1e-4 (its transient never reaches 1e-2 at all).
    """
    predicted = fuzzy_predicted_alpha_min
    small = {"d_out1_step_amplitude": 1e-3, "d_out1_step_time": 50.0,
             "d_out2_step_amplitude": 1e-3, "d_out2_step_time": 50.0}
    from components.system import loop_parameters
    for alpha, grows in ((predicted / 1.25, True), (predicted * 1.25, False)):
        assert (spectral_radius((alpha, alpha)) > 1.0) == grows
        run = reference(loop_parameters(alpha=(alpha, alpha), excitation=small,
                                        gains={1: (1.0, 1.0, 0.0), 2: (1.0, 1.0, 0.0)}),
                        0.1, 1000.0, record=["plant.y2"])
        tail = np.max(np.abs(run["plant.y2"][-2000:]))
        assert (tail > 1e-2) == grows, (alpha, tail)


@pytest.mark.slow
@pytest.mark.parametrize("outer", ["fuzzy", "mpc"])
def test_predicted_bound_agrees_with_the_co_simulation_sweep(outer, native_dir, tmp_path, request):
    """The sweep on the native set (the Python MpcPrefilter in the IDOB-MPC loop): what is
    compared is the analysis and the co-simulation, which the FMU sets share to 1e-10.

    The test's own prediction is the one other tests check (a session fixture, the same
    function at the sweep's step); both batches of the sweep run on one Dask cluster of one
    worker (conftest.py: dask_scheduler)."""
    from scenarios.studies import alpha_sweep
    assert alpha_sweep.STEP == 0.1           # the step of the fixtures' predictions
    predicted = request.getfixturevalue(f"{outer}_predicted_alpha_min")
    alphas = alpha_sweep.window(predicted, 1, 2)
    scheduler = request.getfixturevalue("dask_scheduler")     # started after the prediction
    summary = alpha_sweep.run_sweep(tmp_path, native_dir, alphas, (alpha_sweep.SMALL,),
                                    scheduler=scheduler, progress=False, outers=(outer,),
                                    traces=True)
    assert set(summary) == {"grid_ratio", "step_size", "stop_time", "small_amplitude",
                            "large_amplitude", outer}
    part = summary[outer]
    assert part["predicted_alpha_min"] == pytest.approx(predicted)
    simulated = part["simulated_alpha_min"]
    assert simulated is not None and part["simulated_alpha_min_large_signal"] is None
    assert abs(math.log(simulated / predicted)) <= math.log(alpha_sweep.RATIO) + 1e-9
    runs = {r["alpha"]: r for r in part["runs"]}
    assert not runs[alphas[0]]["stable"] and runs[alphas[-1]]["stable"]
    folder = tmp_path / "alpha_sweep"
    assert (folder / part["figure"]).is_file()
    assert part["figure"] == ("alpha_sweep.png" if outer == "fuzzy" else "alpha_sweep_mpc.png")
    assert all((folder / f"{r['key']}.ssp").is_file() and (folder / f"{r['key']}.csv").is_file()
               for r in part["runs"])
    table = (folder / "runs.csv").read_text().splitlines()
    assert table[0].startswith("outer,key,alpha,amplitude,stable") and len(table) == 1 + len(alphas)


@pytest.mark.parametrize("outer, equal", [
    ("fuzzy", False), ("fuzzy", True),
    pytest.param("mpc", False, marks=pytest.mark.slow), pytest.param("mpc", True, marks=pytest.mark.slow)])
def test_recommendation_respects_every_bound(outer, equal, recommendation):
    """The table is :func:`recommend_alpha`'s (a session fixture: test_schemes checks one too)."""
    from components.analysis.recommend import OUTER_LOOPS
    table = recommendation(outer, equal)
    for r in table:
        assert r.alpha >= r.robust_bound and r.alpha >= r.noise_bound
        assert r.alpha >= 1.5 * r.coupled_bound - 1e-9
        assert r.reason
    radius = OUTER_LOOPS[outer]
    assert radius((table[0].alpha, table[1].alpha)) < 1.0
    if equal:       # on the diagonal the coupled bound is the loop's predicted bound
        assert table[0].coupled_bound == table[1].coupled_bound
        shared = max(r.alpha for r in table)
        assert radius((shared, shared)) < 1.0
        assert radius((table[0].coupled_bound / 1.01,) * 2) >= 1.0
    text = format_table(table)
    assert "robust" in text and "coupled" in text and "noise" in text


def test_sweep_cases_are_keyed_and_built_per_outer_loop(monkeypatch):
    from components.runtime import fuzzy_pi
    from components.system import FUZZY_LOOP, MPC_LOOP
    from scenarios.studies import alpha_sweep
    gains = {1: (1.0, 2.0, -0.01), 2: (3.0, 4.0, 0.02)}
    monkeypatch.setattr(fuzzy_pi, "SPAN2_GAINS", gains)
    cases = {o: alpha_sweep.case(12.0, 0.1, o) for o in alpha_sweep.OUTER_LOOPS}
    assert [c.key for c in cases.values()] == ["alpha_12_amplitude_0.1", "mpc_alpha_12_amplitude_0.1",
                                              "fuzzy_span2_alpha_12_amplitude_0.1"]
    assert cases["mpc"].topology is MPC_LOOP and "mpc" in cases["mpc"].parameters
    assert cases["fuzzy"].topology is FUZZY_LOOP and cases["fuzzy_span2"].topology is FUZZY_LOOP
    span2 = cases["fuzzy_span2"].parameters["fuzzy2"]
    assert (span2["GE"], span2["GCE"], span2["GU"], span2["output_span"], span2["inference"]) == \
        (3.0, 4.0, 0.02, 2, 0)
    assert cases["fuzzy"].parameters["fuzzy1"]["GU"] == fuzzy_pi.DEFAULT_GAINS[1][2]
    assert alpha_sweep.window(14.97, 4, 4) == alpha_sweep.grid(range(8, 17))   # 1.25^12 <= 14.97
    with pytest.raises(ValueError, match="outer loop must be one of"):
        alpha_sweep.case(12.0, 0.1, "pid")


def test_recommendation_refuses_an_unknown_outer_loop():
    with pytest.raises(ValueError, match=r"outer must be one of \['fuzzy', 'mpc'\], got 'pid'"):
        recommend_alpha(outer="pid")


# (output_span, inference) -> slopes of the fuzzy surface along its axes at the origin
FUZZY_SLOPES = [((1, 0), 0.0), ((1, 1), 1.0 / 3.0), ((2, 0), 1.5), ((2, 1), 1.0)]


@pytest.mark.parametrize("mode, slope", FUZZY_SLOPES, ids=[f"span{m[0]}-inference{m[1]}"
                                                           for m, _ in FUZZY_SLOPES])
def test_fuzzy_gradient_is_the_slope_of_each_mode(mode, slope):
    from components.runtime.fuzzy_rules import pi_system
    assert fuzzy_gradient(pi_system(*mode)) == pytest.approx((slope, slope), abs=1e-8)
    model = LoopModel((5.0, 5.0), output_span=mode[0], inference=mode[1])
    if slope == 0.0:
        assert model.fuzzy is None
    else:
        assert model.fuzzy[1] == pytest.approx((slope, slope), abs=1e-8)


def test_span_2_product_sum_loop_is_the_linear_incremental_pi():
    """The loop model's fuzzy part is u0 += GU (GE e + GCE (e - e_prev)), e = -y."""
    gains = {1: (5.5, 10.0, -0.028), 2: (8.1, 16.0, 0.009)}
    model = LoopModel((5.0, 5.0), gains=gains, output_span=2, inference=1)
    assert model.fuzzy[1] == (1.0, 1.0)
    sample, held = model.step_matrix(True), model.step_matrix(False)
    s = model.slices
    for i in (1, 2):
        GE, GCE, GU = gains[i]
        minus_y = np.zeros(model.size)                     # e_i = -y_i as a row of the state
        for j in (1, 2):
            minus_y[s["x", (i, j)]] = -model.elements[(i, j)].c
        u0, e_prev = np.zeros(model.size), np.zeros(model.size)
        u0[s["u0", i]], e_prev[s["e", i]] = 1.0, 1.0
        pi = u0 + GU * (GE * minus_y + GCE * (minus_y - e_prev))
        assert sample[s["u0", i]][0] == pytest.approx(pi, abs=1e-15)
        assert sample[s["e", i]][0] == pytest.approx(minus_y, abs=1e-15)
        assert held[s["u0", i]][0] == pytest.approx(u0, abs=0.0)    # held between samples
        assert held[s["e", i]][0] == pytest.approx(e_prev, abs=0.0)
    hand = LoopModel((5.0, 5.0), gains=gains, gradient=(1.0, 1.0))
    assert np.array_equal(model.monodromy(), hand.monodromy())
    assert spectral_radius((5.0, 5.0), gains=gains, output_span=2, inference=1) == \
        spectral_radius((5.0, 5.0), gains=gains, gradient=(1.0, 1.0))


@pytest.mark.parametrize("make", [
    lambda: LoopModel((15.0, 7.0)),
    lambda: LoopModel((5.0, 5.0), output_span=2, inference=1),
    lambda: MpcLoopModel((15.0, 7.0), 0.1),
], ids=["fuzzy", "fuzzy-span2", "mpc"])
@pytest.mark.parametrize("sample", [False, True])
def test_the_step_matrices_are_the_step_of_each_unit_state_bit_for_bit(make, sample):
    """``step_matrix`` and ``matrices`` step every unit state in one call: the same bits as
    stepping each column of the identity (state and exogenous inputs) on its own."""
    model = make()
    n, m = model.size, len(EXOGENOUS)
    columns = [model._evaluate(v[:n], v[n:], sample) for v in np.eye(n + m)]
    state = np.column_stack([c[0] for c in columns])
    signals = np.column_stack([c[1] for c in columns])
    phi, gamma, c, d = model.matrices(sample)
    assert np.array_equal(phi, state[:, :n]) and np.array_equal(gamma, state[:, n:])
    assert np.array_equal(c, signals[:, :n]) and np.array_equal(d, signals[:, n:])
    assert np.array_equal(model.step_matrix(sample), phi)
