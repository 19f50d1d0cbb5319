"""The master's C stepping kernel (components/cosim/kernel.c) is the Python loop in C.

The same calls in the same order on the same arrays: every scenario's cases
give the same bits with and without it, in both modes and on both FMU sets;
a parameter change splits its stretches; an FMU error stops it with the same
MasterError and the same rows; Ctrl-C stops it with the rows so far; without
a C compiler the master keeps its Python loop and says so once.
"""

from __future__ import annotations

import importlib
import signal

import numpy as np
import pytest

from components.cosim import kernel as kernel_module
from components.cosim.description import loop_system
from components.cosim.master import Master, simulate
from components.runtime.errors import MasterError, SimulationInterrupted
from components.system import loop_parameters

FIG6 = {"d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.01,
        "d_in2_sine_amplitude": 0.1, "d_in2_sine_frequency": 0.01}


def _same_bits(a, b):
    assert a.dtype.names == b.dtype.names and len(a) == len(b)
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), name


@pytest.fixture(params=["python", "native"])
def folder(request, fmu_dir, native_dir):
    return fmu_dir if request.param == "python" else native_dir


@pytest.mark.slow
@pytest.mark.parametrize("name", ["step_output_disturbance", "sinusoidal_input_disturbance",
                                  "setpoint_tracking", "measurement_noise"])
@pytest.mark.parametrize("mode", ["gauss-seidel", "jacobi"])
def test_every_scenario_case_gives_the_same_bits_with_the_kernel(native_dir, name, mode):
    """On the native set, where the kernel does most; the Python set's Fig. 6 is the test
    below. The runs take the FMUs extracted and loaded once for the process (``reuse``, as
    a study's worker does: fresh instances every run, no number depends on it); extracting,
    loading and removing them for every run cost more CPU than the runs themselves."""
    scenario = importlib.import_module(f"scenarios.paper.{name}").build()
    for case in scenario.cases:           # the first 100 s of each, at the scenario's step
        system = loop_system(native_dir, case.parameters, case.topology)
        step = scenario.setup.step_size
        _same_bits(simulate(system, step, 100.0, mode=mode, kernel=True, reuse=True),
                   simulate(system, step, 100.0, mode=mode, kernel=False, reuse=True))


def test_fig6_in_both_modes_gives_the_same_bits_with_the_kernel(folder):
    system = loop_system(folder, loop_parameters(excitation=FIG6))
    for mode in ("gauss-seidel", "jacobi"):
        _same_bits(simulate(system, 0.1, 300.0, mode=mode, kernel=True),
                   simulate(system, 0.1, 300.0, mode=mode, kernel=False))


def test_a_parameter_change_splits_the_stretches_and_gives_the_same_bits(native_dir):
    system = loop_system(native_dir, loop_parameters(excitation=FIG6))
    changes = [(37.3, "fuzzy1.GU", -0.03), (37.3, "idob2.u_max", 0.5), (120.0, "fuzzy2.GE", 9.0)]
    _same_bits(simulate(system, 0.1, 200.0, parameter_changes=changes, kernel=True),
               simulate(system, 0.1, 200.0, parameter_changes=changes, kernel=False))


def test_an_fmu_error_stops_the_kernel_like_the_loop(folder):
    huge = {"d_out1_step_amplitude": 1e308, "d_out1_step_time": 20.0,
            "n1_step_amplitude": 1e308, "n1_step_time": 20.0}
    system = loop_system(folder, loop_parameters(excitation=huge))
    errors = []
    for kernel in (True, False):
        with pytest.raises(MasterError) as info:
            simulate(system, 0.1, 60.0, kernel=kernel)
        errors.append(info.value)
    with_kernel, without = errors
    assert str(with_kernel) == str(without) and "make an output non-finite" in str(with_kernel)
    assert with_kernel.instance == without.instance and with_kernel.call == without.call
    _same_bits(with_kernel.results, without.results)
    assert len(with_kernel.results) == 200


def test_ctrl_c_stops_a_kernel_run_with_the_rows_so_far(native_dir, monkeypatch):
    system = loop_system(native_dir, loop_parameters(excitation=FIG6))

    def interrupt(signum, frame):
        raise KeyboardInterrupt
    previous = signal.signal(signal.SIGALRM, interrupt)
    run, chunks = kernel_module.Kernel.run, []

    def run_then_arm(self, k_from, k_to, rows):     # a real signal, once rows exist
        chunks.append(k_to)
        if len(chunks) == 3:                        # however slow the machine
            signal.setitimer(signal.ITIMER_REAL, 0.001)
        return run(self, k_from, k_to, rows)
    try:
        with Master(system) as master:
            clean = master.simulate(0.1, 20000.0)
            chunks.clear()
            monkeypatch.setattr(kernel_module.Kernel, "run", run_then_arm)
            with pytest.raises(SimulationInterrupted) as info:
                master.simulate(0.1, 20000.0)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    partial = info.value.results
    assert 0 < len(partial) < len(clean)
    for name in partial.dtype.names:
        assert np.array_equal(partial[name], clean[name][:len(partial)]), name


def test_without_a_compiler_the_master_keeps_its_loop_and_says_so_once(native_dir, monkeypatch,
                                                                       capsys, tmp_path):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.setattr(kernel_module, "CACHE", tmp_path)
    monkeypatch.setattr(kernel_module, "_loaded", {})
    system = loop_system(native_dir, loop_parameters())
    first = simulate(system, 0.1, 10.0)
    second = simulate(system, 0.1, 10.0)
    err = capsys.readouterr().err
    assert err.count("the master's C kernel is not available") == 1
    assert "the runs take the Python loop" in err
    _same_bits(first, second)
