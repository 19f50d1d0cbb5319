"""SSP archives: round trip, schema, and the same loop in libcosim and fmpy.ssp."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.cosim.ssp import Experiment, fmpy_parameter_set, read_ssp, write_ssp
from components.system import loop_parameters

SIGNALS = ("plant.y1", "plant.y2", "idob1.u", "idob2.u")


@pytest.fixture(scope="module")
def fig6_archive(fmu_dir, tmp_path_factory):
    exc = {"d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.01,
           "d_in2_sine_amplitude": 0.1, "d_in2_sine_frequency": 0.01,
           "r1_step_amplitude": 0.02, "r1_step_time": 50.0}
    system = loop_system(fmu_dir, loop_parameters(alpha=(15.0, 15.0), excitation=exc,
                                                  idob_extra={"order": 1}))
    path = write_ssp(tmp_path_factory.mktemp("ssp") / "fig6.ssp", system,
                     Experiment(0.0, 300.0, 0.1))
    return system, path


def test_round_trip_reproduces_the_run_exactly(fig6_archive, tmp_path):
    system, path = fig6_archive
    back, experiment = read_ssp(path, tmp_path)
    assert experiment == Experiment(0.0, 300.0, 0.1)
    assert back.parameters == {k: v for k, v in system.parameters.items() if v}
    assert back.connections == system.connections
    a = simulate(system, 0.1, 300.0)
    b = simulate(back, experiment.step_size, experiment.stop_time)
    assert all(np.array_equal(a[n], b[n]) for n in a.dtype.names)


def test_system_structure_is_schema_valid(fig6_archive):
    from fmpy.ssp.ssd import read_ssd
    ssd = read_ssd(str(fig6_archive[1]), validate=True)
    assert {c.name for c in ssd.system.elements} == set(fig6_archive[0].components)


def test_libcosim_runs_the_same_archive_like_the_jacobi_master(fig6_archive):
    pytest.importorskip("libcosimpy")
    system, path = fig6_archive
    script = textwrap.dedent("""
        import json, sys
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        log_output_level(CosimLogLevel.ERROR)
        execution = CosimExecution.from_ssp_file(sys.argv[1])
        index = {s.name.decode(): s.index for s in execution.slave_infos()}
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        wanted = []
        for signal in json.loads(sys.argv[2]):
            instance, variable = signal.split(".")
            ref = [v.reference for v in execution.slave_variables(index[instance])
                   if v.name.decode() == variable][0]
            wanted.append((index[instance], ref))
        rows = []
        for _ in range(int(sys.argv[3])):
            execution.step(1)
            rows.append([observer.last_real_values(s, [r])[0] for s, r in wanted])
        print(json.dumps(rows))
    """)
    result = subprocess.run([sys.executable, "-c", script, str(path), json.dumps(SIGNALS), "3000"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    cosim = np.array(json.loads(result.stdout.strip().splitlines()[-1]))
    jacobi = simulate(system, 0.1, 300.0, mode="jacobi")
    for j, name in enumerate(SIGNALS):
        # libcosim observes after each step: rows are t = 0.1 ... 300
        assert np.max(np.abs(cosim[:, j] - jacobi[name][1:])) <= 1e-9, name
    assert np.ptp(cosim[:, 0]) > 0.01


def test_fmpy_simulate_ssp_lags_the_labels_by_one_step(fig6_archive):
    """fmpy.ssp.simulate_ssp: Jacobi, connectors start at 0, values after the step at t_k are
    labelled t_k, and it ignores the SSD's parameter bindings (we pass them as a set)."""
    from fmpy.ssp.simulation import simulate_ssp
    system, path = fig6_archive
    fmpy_run = simulate_ssp(str(path), stop_time=300.0, step_size=0.1,
                            parameter_set=fmpy_parameter_set(system))
    jacobi = simulate(system, 0.1, 300.0, mode="jacobi")
    rows = len(jacobi) - 1
    for name in SIGNALS:
        assert np.max(np.abs(fmpy_run[name][:rows] - jacobi[name][1:])) <= 1e-9, name
