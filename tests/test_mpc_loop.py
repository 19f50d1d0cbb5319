"""The IDOB-MPC loop (DESIGN 1) through the same master, SSP writer, reference and engines.

Five instances (excitation, plant, mpc, idob1, idob2) as one Topology, on the Python and
on the native FMUs: the reference simulator equals the Gauss-Seidel master within 1e-9,
libcosim and ecos on the written ``.ssp`` equal the Jacobi master within 1e-9.
"""

from __future__ import annotations

import numpy as np
import pytest

from components.cosim import libcosim
from components.cosim.description import loop_system
from components.cosim.ecos import run_ssp
from components.cosim.master import simulate
from components.cosim.ssp import LIBCOSIM_SERIAL, Experiment, write_ssp
from components.reference import simulate as reference
from components.system import MPC_LOOP, loop_parameters

H, STOP = 0.5, 300.0
ENGINE_STOP = 150.0      # libcosim and ecos: past every event of EXCITATION
EXCITATION = {"r1_step_amplitude": 0.05, "r1_step_time": 10.0,
              "d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.01,
              "d_in2_step_amplitude": 0.1, "d_in2_step_time": 100.0}
# (no d_out steps: ecos reads plant.y after setting the new d_out, the Jacobi master before)
SIGNALS = ("plant.y1", "plant.y2", "idob1.u", "idob2.u", "mpc.u01", "mpc.u02")


@pytest.fixture(scope="module", params=["python", "native"])
def mpc_system(request, fmu_dir):
    """The loop on the Python FMUs and on the native ones (the native MpcPrefilter too)."""
    parameters = loop_parameters(alpha=(15.0, 15.0), excitation=EXCITATION, topology=MPC_LOOP)
    folder = fmu_dir if request.param == "python" else fmu_dir / "native"
    return parameters, loop_system(folder, parameters, MPC_LOOP)


def test_reference_equals_the_gauss_seidel_master_on_the_mpc_loop(mpc_system):
    parameters, system = mpc_system
    master = simulate(system, H, STOP)
    ref = reference(parameters, H, STOP, topology=MPC_LOOP)
    assert master.dtype.names == ref.dtype.names
    worst = max(float(np.max(np.abs(master[n] - ref[n]))) for n in master.dtype.names)
    assert worst <= 1e-9
    assert np.ptp(master["mpc.u01"]) > 1e-3 and np.ptp(master["idob2.u"]) > 1e-3


def test_libcosim_and_ecos_equal_the_jacobi_master_on_the_mpc_loop(mpc_system, tmp_path):
    """Over ENGINE_STOP (150 s): both events of EXCITATION (the set-point step at 10 s, the
    input step at 100 s) and 50 s after; most of the test's time is the start-up of the
    two engine processes, not the length."""
    _, system = mpc_system
    archive = write_ssp(tmp_path / "mpc.ssp", system, Experiment(0.0, ENGINE_STOP, H))
    jacobi = simulate(system, H, ENGINE_STOP, mode="jacobi")
    cosim = libcosim.run_ssp(archive, H, ENGINE_STOP, SIGNALS, isolated=True)
    for name in SIGNALS:
        assert np.max(np.abs(cosim[name] - jacobi[name][1:])) <= 1e-9, name
    ecos = run_ssp(archive, H, ENGINE_STOP, ("plant.y1", "plant.y2"), isolated=True)
    for name in ("plant.y1", "plant.y2"):
        assert np.max(np.abs(ecos[name] - jacobi[name])) <= 1e-9, name


@pytest.mark.slow
def test_a_kept_scenario_ssp_of_the_mpc_loop_reruns_to_its_csv(fmu_dir, tmp_path):
    """The runner's kept ``idob_mpc_alpha23.ssp`` (Fig. 4): the reference simulator on its
    parameters reproduces the CSV, and libcosim on it equals the Jacobi master (1e-9)."""
    from components.cosim.ssp_read import read_ssp
    from components.results import read_csv
    from scenarios.paper import step_output_disturbance
    from scenarios.runner import Experiment as RunExperiment
    from scenarios.runner import run_case
    case = next(c for c in step_output_disturbance.cases() if c.key == "idob_mpc_alpha23")
    record, _ = run_case(case, RunExperiment(300.0, events={1: 100.0, 2: 600.0}), tmp_path,
                         fmu_dir)
    assert record.error is None
    kept = read_csv(tmp_path / f"{case.key}.csv")
    system, experiment = read_ssp(tmp_path / f"{case.key}.ssp", tmp_path / "extracted")
    assert experiment == Experiment(0.0, 300.0, 0.1, LIBCOSIM_SERIAL)
    again = reference(system.parameters, experiment.step_size, experiment.stop_time,
                      topology=MPC_LOOP)
    for name in kept.dtype.names:
        assert np.max(np.abs(again[name] - kept[name])) <= 1e-9, name
    jacobi = simulate(system, experiment.step_size, experiment.stop_time, mode="jacobi")
    cosim = libcosim.run_ssp(tmp_path / f"{case.key}.ssp", experiment.step_size,
                             experiment.stop_time, SIGNALS, isolated=True)
    for name in SIGNALS:
        assert np.max(np.abs(cosim[name] - jacobi[name][1:])) <= 1e-9, name
