"""The native MpcPrefilter (issue 19): its QP solver against daqp, and the block against the
Python block on every IDOB-MPC scenario case.

- ``qp.c`` (the dual active-set solver of the FMU's ``sources/``, compiled alone) equals
  daqp, the oracle, within 1e-9 on 1,000 seeded random feasible problems of the block's
  sizes (``2 Nc`` moves, ``Nc`` up to ``MAX_CONTROL_HORIZON``; the box of the rate limit
  and the cumulative-sum rows of the level limits, relaxed as the block relaxes them),
  says ``QP_INFEASIBLE`` for problems that have no solution, and stops at its iteration
  bound with ``QP_ITERATIONS``.
- Every IDOB-MPC case of every paper scenario, at full length on the native set: the
  native FMU's ``u01, u02`` equal the Python block's (components/runtime/mpc.py) driven by
  the same recorded inputs, within 1e-10 (the loops themselves, both sets, are compared in
  tests/test_native.py for their first 150 s).
"""

from __future__ import annotations

import ctypes
import importlib
import subprocess

import numpy as np
import pytest

from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.runtime.mpc import Mpc
from components.runtime.work import MAX_CONTROL_HORIZON

QP_OK, QP_INFEASIBLE, QP_ITERATIONS = 0, 2, 3
_P = ctypes.POINTER(ctypes.c_double)


class _Info(ctypes.Structure):
    _fields_ = [("iterations", ctypes.c_int), ("max_iterations", ctypes.c_int)]


@pytest.fixture(scope="module")
def qp(native, tmp_path_factory):
    """``solve(H, f, lower, upper, A, row_lower, row_upper, max_iterations)`` of qp.c as
    shipped in the native MpcPrefilter.fmu's sources/: ``(status, x, iterations)``."""
    sources = native["MpcPrefilter"][1] / "sources"
    library = tmp_path_factory.mktemp("qp") / "libqp.so"
    subprocess.run(["cc", "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror",
                    str(sources / "qp.c"), "-o", str(library), "-lm"], check=True)
    lib = ctypes.CDLL(str(library))
    lib.qp_work_size.restype = ctypes.c_long
    lib.qp_work_size.argtypes = [ctypes.c_int, ctypes.c_int]

    def solve(H, f, lower, upper, A, row_lower, row_upper, max_iterations=100000):
        n, m = len(f), len(row_lower)
        x, work = np.zeros(n), np.zeros(lib.qp_work_size(n, m))
        info = _Info(0, max_iterations)
        arrays = [np.ascontiguousarray(a, float) for a in
                  (H, f, lower, upper, A if m else np.zeros((1, n)), row_lower, row_upper)]
        pointers = [a.ctypes.data_as(_P) for a in arrays]
        if not m:
            pointers[5] = pointers[6] = None
        status = lib.qp_solve(n, *pointers[:4], m, *pointers[4:], x.ctypes.data_as(_P),
                              work.ctypes.data_as(_P), ctypes.byref(info))
        return status, x, info.iterations
    return solve


def _problem(rng):
    """A random feasible problem of the block's form and sizes, and daqp's arguments."""
    Nc = int(rng.choice([1, 2, 5, 10, 20, 40, MAX_CONTROL_HORIZON]))
    n = 2 * Nc
    M = rng.normal(size=(n, n))
    H = M @ M.T + rng.uniform(1e-3, 1.0) * n * np.eye(n)
    f = rng.normal(size=n) * rng.choice([0.1, 10.0, 1e3])
    rate = rng.uniform(0.01, 2.0)
    lower, upper = np.full(n, -rate), np.full(n, rate)
    if rng.random() < 0.6:                    # level limits: cumulative sums, relaxed
        A = np.kron(np.tril(np.ones((Nc, Nc))), np.eye(2))
        reach = np.repeat(np.arange(1.0, Nc + 1), 2) * rate
        low, high = sorted(rng.uniform(-3.0, 3.0, size=2))
        row_lower, row_upper = np.minimum(low, reach), np.maximum(high, -reach)
    else:
        A, row_lower, row_upper = np.zeros((0, n)), np.zeros(0), np.zeros(0)
    return H, f, lower, upper, A, row_lower, row_upper


def test_the_qp_solver_equals_daqp_on_1000_seeded_problems(qp):
    daqp = pytest.importorskip("daqp")
    rng = np.random.default_rng(20261217)
    worst, active = 0.0, 0
    for trial in range(1000):
        H, f, lower, upper, A, row_lower, row_upper = _problem(rng)
        status, x, _ = qp(H, f, lower, upper, A, row_lower, row_upper)
        expected, _, flag, _ = daqp.solve(H.copy(), f, A, np.concatenate((upper, row_upper)),
                                          np.concatenate((lower, row_lower)), primal_tol=1e-12,
                                          iter_limit=100000)
        assert flag == 1 and status == QP_OK, (trial, flag, status)
        worst = max(worst, float(np.max(np.abs(x - expected))) / max(1.0, np.max(np.abs(expected))))
        active += bool(np.any(np.isclose(np.abs(x), upper, rtol=0.0, atol=1e-12)))
    print(f"qp.c vs daqp: worst relative difference {worst:.3g}; {active} of 1000 at a bound")
    assert worst <= 1e-9
    assert active > 500          # most problems have active constraints: the QP is tested


@pytest.mark.parametrize("n", [2, 10, 40])
def test_the_qp_solver_says_infeasible_and_stops_at_its_iteration_bound(qp, n):
    rng = np.random.default_rng(n)
    lower, upper = -np.ones(n), np.ones(n)
    needs = np.array([n + 0.5])              # sum x >= n + 0.5 with every |x| <= 1: impossible
    status, _, _ = qp(np.eye(n), rng.normal(size=n), lower, upper, np.ones((1, n)), needs,
                      np.array([1e31]))
    assert status == QP_INFEASIBLE
    H, f, lower, upper, A, row_lower, row_upper = _problem(np.random.default_rng(7))
    f = np.full(len(f), 1e3)                 # every bound active: many iterations
    status, _, iterations = qp(H, f, lower, upper, A, row_lower, row_upper, max_iterations=1)
    assert status == QP_ITERATIONS and iterations == 1


def _mpc_cases():
    for name in ("step_output_disturbance", "sinusoidal_input_disturbance",
                 "setpoint_tracking", "measurement_noise"):
        scenario = importlib.import_module(f"scenarios.paper.{name}").build()
        for case in scenario.cases:
            if case.topology.name == "mpc":
                yield pytest.param(scenario.setup, case, id=f"{name}-{case.key}")


@pytest.mark.parametrize("setup, case", list(_mpc_cases()))
def test_the_native_mpc_equals_the_python_block_on_every_idob_mpc_case(native_dir, setup, case):
    H, stop = setup.step_size, setup.stop_time
    run = simulate(loop_system(native_dir, case.parameters, case.topology), H, stop)
    block = Mpc.from_parameters(case.parameters.get("mpc", {}))
    expected = np.empty((len(run), 2))
    for k in range(len(run)):
        inputs = [run[f"excitation.r{i}"][k] for i in (1, 2)] + \
                 [run[f"plant.y{i}_meas"][k] for i in (1, 2)]
        expected[k] = block.evaluate(inputs)
        block.do_step(k * H, H, inputs)
    actual = np.column_stack([run["mpc.u01"], run["mpc.u02"]])
    assert np.ptp(actual) > 0.0
    assert np.max(np.abs(actual - expected)) <= 1e-10 * max(1.0, np.max(np.abs(expected)))


@pytest.mark.parametrize("sample_time, Np, Nc", [(1.0, 60, 20), (0.3, 12, 4)])
def test_the_native_free_response_kept_over_a_wrapped_ring_equals_the_python_sums(
        native_dir, sample_time, Np, Nc):
    """The native block updates its free response per sample; the Python block sums it over
    every past move (numpy's correlate). Over more samples than the ring holds (1,000 s: the
    ring of 633 / 2,110 moves wraps), driven by sines, both give the same u0 within 1e-10."""
    from components.cosim.description import System
    from components.system import FIG6_EXCITATION
    parameters = {"sample_time": sample_time, "Np": Np, "Nc": Nc}
    H, stop = 0.1, (1000.0 if sample_time == 1.0 else 700.0)
    system = System({"excitation": native_dir / "Excitation.fmu",
                     "mpc": native_dir / "MpcPrefilter.fmu"},
                    [("excitation.d_in1", "mpc.y1"), ("excitation.d_in2", "mpc.y2")],
                    {"excitation": dict(FIG6_EXCITATION), "mpc": parameters})
    run = simulate(system, H, stop, progress=False)
    block = Mpc.from_parameters(parameters)
    assert stop / sample_time > block.design.settle          # the ring wraps
    expected = np.empty((len(run), 2))
    for k in range(len(run)):
        inputs = [0.0, 0.0, run["excitation.d_in1"][k], run["excitation.d_in2"][k]]
        expected[k] = block.evaluate(inputs)
        block.do_step(k * H, H, inputs)
    actual = np.column_stack([run["mpc.u01"], run["mpc.u02"]])
    assert np.ptp(actual) > 0.0
    assert np.max(np.abs(actual - expected)) <= 1e-10 * max(1.0, np.max(np.abs(expected)))


def test_a_sample_solves_its_qp_once(open_native):
    """With limits, the QP of a sample is solved when its inputs are set (the outputs are
    evaluated then) and the step takes that result: the step's own work is the free
    response's update alone, far below one QP solve (work units: components/runtime/work.py)."""
    from ctypes import c_ulonglong, c_void_p
    o = open_native("MpcPrefilter")
    o.start(0.0, {"u_min": -0.05, "u_max": 0.05, "du_max": 0.01})
    work = o.fmu.dll.idobfuzzy_work
    work.restype, work.argtypes = c_ulonglong, [c_void_p]
    costs = []
    for k, r in enumerate((0.1, -0.2, 0.3)):
        start = work(o.fmu.component)
        o.set(r1=r, r2=-r)                       # a sample instant: the QP, once
        evaluated = work(o.fmu.component)
        o.fmu.doStep(5.0 * k, 5.0)
        costs.append((evaluated - start, work(o.fmu.component) - evaluated))
    assert all(solve > 0 and step * 10 < solve for solve, step in costs), costs
