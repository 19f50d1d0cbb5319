"""The FMPy master against the reference simulator; its errors (DESIGN section 8)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.commands import StepProgress
from components.cosim.description import System, loop_system
from components.cosim.master import Master, MasterError, simulate
from components.results import read_csv, write_csv
from components.reference import simulate as reference
from components.schedule import AlgebraicLoopError
from components.system import CONNECTIONS, loop_parameters

FIG4 = {"d_out1_step_amplitude": 0.1, "d_out1_step_time": 100.0,
        "d_out2_step_amplitude": 0.1, "d_out2_step_time": 600.0}


def assert_same_signals(a, b, tolerance):
    assert a.dtype.names == b.dtype.names
    worst = max(float(np.max(np.abs(a[n] - b[n]))) for n in a.dtype.names)
    assert worst <= tolerance, worst


def test_gauss_seidel_equals_the_reference_on_fig6(fmu_dir, fig6_excitation):
    parameters = loop_parameters(excitation=fig6_excitation)
    master = simulate(loop_system(fmu_dir, parameters), 0.1, 1500.0)
    assert len(master) == 15001
    assert_same_signals(master, reference(parameters, 0.1, 1500.0), 1e-9)
    assert np.max(np.abs(master["idob1.d_hat"])) > 0.05   # the loop is really excited


def test_gauss_seidel_equals_the_reference_on_fig4_at_half_second_steps(fmu_dir):
    # H = 0.5 divides none of the real delays 9.0 (it does), 1.8, 6.4, 1.1 (it does not)
    parameters = loop_parameters(excitation=FIG4)
    master = simulate(loop_system(fmu_dir, parameters), 0.5, 1500.0)
    assert_same_signals(master, reference(parameters, 0.5, 1500.0), 1e-9)


def test_jacobi_reads_every_output_before_setting_inputs(fmu_dir, fig6_excitation):
    system = loop_system(fmu_dir, loop_parameters(excitation=fig6_excitation))
    gs = simulate(system, 0.1, 100.0)
    jacobi = simulate(system, 0.1, 100.0, mode="jacobi")
    # same start (initialisation propagates in dependency order), one-step lag later
    assert np.array_equal(gs[:1].tolist(), jacobi[:1].tolist())
    assert 0.0 < np.max(np.abs(gs["idob1.u"] - jacobi["idob1.u"])) < 1e-2


def test_algebraic_loop_is_refused_by_name(fmu_dir):
    connections = [c for c in CONNECTIONS if c != ("plant.y1_meas", "fuzzy1.y")]
    connections.append(("idob1.d_hat", "fuzzy1.y"))
    system = loop_system(fmu_dir)
    system = System(system.components, connections)
    with pytest.raises(AlgebraicLoopError) as info:
        Master(system)
    assert info.value.loop == ["fuzzy1.u0", "idob1.u0", "idob1.d_hat", "fuzzy1.y", "fuzzy1.u0"]
    assert "fuzzy1.u0 -> idob1.u0 -> idob1.d_hat -> fuzzy1.y -> fuzzy1.u0" in str(info.value)


def test_nan_parameter_mid_run_stops_with_the_culprit_and_keeps_results(fmu_dir, fig6_excitation):
    system = loop_system(fmu_dir, loop_parameters(excitation=fig6_excitation))
    with pytest.raises(MasterError) as info:
        simulate(system, 0.1, 100.0, parameter_changes=[(50.0, "fuzzy1.GU", math.nan)])
    error = info.value
    assert (error.instance, error.call, error.time) == ("fuzzy1", "set parameter GU", 50.0)
    assert any("GU must be finite" in line for line in error.log)
    assert "fuzzy1: set parameter GU failed at t = 50.0" in str(error)
    assert len(error.results) == 500 and error.results["time"][-1] == pytest.approx(49.9)
    clean = simulate(system, 0.1, 49.9)
    assert_same_signals(error.results, clean, 0.0)


def test_failing_fmu_call_names_instance_time_and_call(fmu_dir):
    # a disturbance that overflows the plant's output from t = 20 s
    huge = {"d_out1_step_amplitude": 1e308, "d_out1_step_time": 20.0,
            "n1_step_amplitude": 1e308, "n1_step_time": 20.0}
    system = loop_system(fmu_dir, loop_parameters(excitation=huge))
    with pytest.raises(MasterError) as info:
        simulate(system, 0.1, 60.0)
    error = info.value
    assert error.instance == "plant" and error.call == "fmi2SetReal"
    assert any("d_out1 = 1e+308" in line and "n1 = 1e+308" in line and "non-finite" in line
               for line in error.log)
    assert len(error.results) == round(error.time / 0.1)


def test_unknown_parameter_is_refused_before_running(fmu_dir):
    with pytest.raises(ValueError, match="idob1 has no parameter 'beta'"):
        Master(loop_system(fmu_dir, {"idob1": {"beta": 1.0}}))


def test_results_round_trip_through_csv(tmp_path, fmu_dir):
    results = simulate(loop_system(fmu_dir, loop_parameters(excitation=FIG4)), 0.5, 200.0)
    back = read_csv(write_csv(tmp_path / "run.csv", results))
    assert back.dtype.names == results.dtype.names
    assert_same_signals(back, results, 0.0)


@pytest.mark.parametrize("tty, enabled, shown", [(False, None, False), (True, None, True),
                                                  (True, False, False), (False, True, True)])
def test_progress_bar_only_on_a_terminal_after_two_seconds(monkeypatch, capsys, tty, enabled,
                                                           shown):
    import sys
    monkeypatch.setattr(sys.stderr, "isatty", lambda: tty)
    bar = StepProgress(256, enabled)
    assert (bar.bar is not None) == shown
    bar.update(64)                           # within the first two seconds: nothing yet
    assert capsys.readouterr().err == ""
    if bar.bar is not None:
        assert bar.bar.delay == 2.0
        bar.bar.start_t -= 3.0               # as if three seconds had passed
        bar.bar.last_print_t -= 3.0
    bar.update(128)
    bar.close()
    assert ("128/256" in capsys.readouterr().err) == shown


def test_gauss_seidel_equals_the_reference_from_a_later_start(fmu_dir):
    """t_start = 5 s, H = 0.3 s, sampled blocks whose sample times H does not divide."""
    parameters = loop_parameters(excitation={**FIG4, "d_out1_step_time": 20.0,
                                             "d_out2_step_time": 40.0},
                                 idob_extra={"sample_time": 0.5}, fuzzy_extra={"sample_time": 1.0})
    master = simulate(loop_system(fmu_dir, parameters), 0.3, 305.0, start_time=5.0)
    assert master["time"][0] == 5.0 and len(master) == 1001
    assert_same_signals(master, reference(parameters, 0.3, 305.0, start_time=5.0), 1e-9)


@pytest.mark.parametrize("fmu_set", ["python", "native"])
def test_reuse_keeps_each_library_loaded_and_changes_no_number(fmu_dir, monkeypatch, fmu_set):
    """With ``reuse`` a run takes its FMPy FMU2Slave objects (loaded libraries) from the
    process's pool (components/cosim/extracted.py) and gives them back; the next run loads
    none, and every run gives the bits of a run without reuse, also after a failed one."""
    from fmpy.fmi2 import FMU2Slave
    folder = fmu_dir / "native" if fmu_set == "native" else fmu_dir
    system = loop_system(folder, loop_parameters(alpha=(14.0, 17.0)))
    loaded, init = [], FMU2Slave.__init__

    def counted(self, *args, **kwargs):
        loaded.append(kwargs.get("instanceName"))
        init(self, *args, **kwargs)
    monkeypatch.setattr(FMU2Slave, "__init__", counted)
    fresh = simulate(system, 0.1, 30.0)
    assert len(loaded) == 6
    first = simulate(system, 0.1, 30.0, reuse=True)
    broken = System(system.components, system.connections,
                    {**system.parameters, "idob2": {"alpha": -1.0}})
    with pytest.raises(MasterError, match="alpha must be > 0"):
        simulate(broken, 0.1, 30.0, reuse=True)
    loaded.clear()
    again = simulate(system, 0.1, 30.0, reuse=True)
    assert loaded == []                       # every instance from a loaded library
    for name in fresh.dtype.names:
        assert np.array_equal(fresh[name], first[name]) and \
            np.array_equal(fresh[name], again[name]), name
