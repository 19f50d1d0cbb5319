"""The loop closed around a plant FMU from another toolchain (issue 17, item 3).

tests/foreign_plant/ is a hand-written FMI 2.0 plant FMU that shares no code with ours:
the paper's perturbed plant (our GrindingCircuit's defaults) under names of its own, with
no disturbance or noise inputs. :func:`components.system.foreign_plant_loop` puts our
PlantPorts adapter around it (``v = u + d_in``, ``y = yp + d_out``, ``y_meas = y + n``).

- Both outer loops, every excitation channel at once (set points, input sines, output
  steps, noise): the loop equals the same loop on our GrindingCircuit within 1e-9, in the
  master's Gauss-Seidel order.
- A run of the runner keeps an ``.ssp`` that holds the foreign FMU; libcosim reruns it as
  the master's Jacobi mode does (libcosim steps Jacobi-fashion: the adapter's
  feedthrough then delays by a step, so the Jacobi run differs from the Gauss-Seidel one).
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from components.cosim import libcosim
from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.system import FUZZY_LOOP, MPC_LOOP, foreign_plant_loop, loop_parameters
from native_helpers import FOREIGN_NAMES
from scenarios.runner import Case, Experiment, run_case

EVERY_CHANNEL = {"r1_step_amplitude": 0.1, "r1_step_time": 0.0, "r2_step_amplitude": -0.05,
                 "r2_step_time": 60.0, "d_in1_sine_amplitude": 0.1,
                 "d_in1_sine_frequency": 0.01, "d_in2_sine_amplitude": 0.05,
                 "d_in2_sine_frequency": 0.02, "d_out1_step_amplitude": 0.05,
                 "d_out1_step_time": 100.0, "d_out2_step_amplitude": 0.05,
                 "d_out2_step_time": 150.0, "n1_noise_std": 0.002, "n2_noise_std": 0.002}
SIGNALS = ("plant.y1", "plant.y2", "plant.y1_meas", "plant.y2_meas", "idob1.u", "idob2.u")


@pytest.mark.parametrize("base", [FUZZY_LOOP, MPC_LOOP], ids=["fuzzy", "mpc"])
def test_the_foreign_plant_loop_equals_the_grinding_circuit_loop(foreign_fmu, native_dir,
                                                                 base):
    foreign = foreign_plant_loop(base, foreign_fmu, FOREIGN_NAMES)
    assert foreign.instances["plant"] == "PlantPorts" and "process" in foreign.instances
    ours = simulate(loop_system(native_dir, loop_parameters(excitation=EVERY_CHANNEL,
                                                           topology=base), base),
                    0.1, 300.0, progress=False)
    theirs = simulate(loop_system(native_dir, loop_parameters(excitation=EVERY_CHANNEL,
                                                             topology=foreign), foreign),
                      0.1, 300.0, progress=False)
    assert np.array_equal(ours["time"], theirs["time"])
    for name in SIGNALS:
        assert np.max(np.abs(theirs[name] - ours[name])) <= 1e-9, name
    assert np.ptp(ours["plant.y2"]) > 0.05 and np.ptp(ours["idob1.u"]) > 0.05


def test_a_kept_ssp_names_the_foreign_fmu_and_reruns_in_libcosim(foreign_fmu, native_dir,
                                                                 tmp_path):
    pytest.importorskip("libcosimpy")
    foreign = foreign_plant_loop(FUZZY_LOOP, foreign_fmu, FOREIGN_NAMES)
    case = Case("foreign_fig6", "IDOB-FUZZY around a foreign plant",
                loop_parameters(excitation=EVERY_CHANNEL, topology=foreign), topology=foreign)
    record, rows = run_case(case, Experiment(200.0, 0.1, persistent=True), tmp_path,
                            native_dir)                      # the sines persist
    assert record.error is None and record.stable
    archive = tmp_path / "foreign_fig6.ssp"
    with zipfile.ZipFile(archive) as ssp:
        assert {"resources/ForeignPlant.fmu", "resources/PlantPorts.fmu"} <= set(ssp.namelist())
        assert 'name="process"' in ssp.read("SystemStructure.ssd").decode()
    cosim = libcosim.run_ssp(archive, 0.1, 200.0, SIGNALS, isolated=True)
    jacobi = simulate(loop_system(native_dir, case.parameters, foreign), 0.1, 200.0,
                      mode="jacobi", progress=False)
    for name in SIGNALS:
        assert np.max(np.abs(cosim[name] - jacobi[name][1:])) <= 1e-9, name
    assert np.max(np.abs(jacobi["plant.y1"] - rows["plant.y1"])) > 1e-6   # Jacobi differs


def test_the_reference_simulator_refuses_a_foreign_plant(foreign_fmu):
    from components.reference import simulate as reference_simulate
    foreign = foreign_plant_loop(FUZZY_LOOP, foreign_fmu, FOREIGN_NAMES)
    with pytest.raises(ValueError, match="not the FMUs of \\['plant', 'process'\\]"):
        reference_simulate({}, 0.1, 1.0, topology=foreign)


@pytest.mark.parametrize("names, message", [
    (("a", "b", "c"), "four different variables"), (("a", "a", "c", "d"), "four different"),
])
def test_a_foreign_loop_needs_four_names(foreign_fmu, names, message):
    with pytest.raises(ValueError, match=message):
        foreign_plant_loop(FUZZY_LOOP, foreign_fmu, names, ports_fmu=foreign_fmu)


@pytest.mark.parametrize("names, message", [
    (("ore_feed", "water", "size", "load"), "'size' \\(for y1\\) must be an output of the "
                                           "plant FMU; it is no variable of it"),
    (("particle_size", "water", "ore_feed", "circulating_load"),
     "'particle_size' \\(for u1\\) must be an input of the plant FMU; it is its output"),
])
def test_a_name_that_is_no_variable_of_its_kind_is_refused_before_a_run(foreign_fmu, names,
                                                                        message):
    with pytest.raises(ValueError, match=message):
        foreign_plant_loop(FUZZY_LOOP, foreign_fmu, names, ports_fmu=foreign_fmu)


def test_a_missing_plant_fmu_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.fmu does not exist"):
        foreign_plant_loop(FUZZY_LOOP, tmp_path / "nothing.fmu")


def test_monte_carlo_around_a_foreign_plant_perturbs_the_idobs_model(foreign_fmu, native_dir,
                                                                     tmp_path, dask_scheduler):
    """Two samples, IDOB-FUZZY and IDOB-MPC, 100 s: each run equals the same scheme on our
    GrindingCircuit (its defaults, the foreign plant's equations) with the Idobs designed on
    the sample's drawn nominal model."""
    import json

    from scenarios.studies import monte_carlo
    schemes = ("idob_fuzzy", "idob_mpc")
    summary = monte_carlo.run_monte_carlo(2, out=tmp_path, fmus=native_dir,
                                          scheduler=dask_scheduler, stop=100.0, progress=False,
                                          schemes=schemes, plant_fmu=foreign_fmu,
                                          fmu_names=FOREIGN_NAMES, traces=True)
    assert summary["perturbed"].startswith("nominal") and not summary["failed_samples"]
    with zipfile.ZipFile(tmp_path / "monte_carlo" / "runs" / "sample_0_idob_mpc.ssp") as ssp:
        assert "resources/ForeignPlant.fmu" in ssp.namelist()      # the runs were around it
    with pytest.raises(ValueError, match="schemes without Idobs \\['fuzzy'\\]"):
        monte_carlo.run_monte_carlo(1, out=tmp_path / "b", fmus=native_dir,
                                    scheduler=dask_scheduler, schemes=("idob_fuzzy", "fuzzy"),
                                    plant_fmu=foreign_fmu, fmu_names=FOREIGN_NAMES)
    samples = json.loads((tmp_path / "monte_carlo" / "samples.json").read_text())
    for sample in samples:
        drawn = monte_carlo.draw_plant(1, sample["index"], 0.1)
        assert sample["nominal"]["g11"][0] == drawn["g11"].K
        for scheme in schemes:
            chosen = monte_carlo.SCHEMES[scheme]
            outer = monte_carlo.OUTER_LOOPS[chosen.outer]
            ours = Case("ours", "ours", outer.parameters(
                alpha=(chosen.alpha,) * 2, excitation=monte_carlo.EXCITATION, nominal=drawn),
                topology=outer.topology)
            record, _ = run_case(ours, monte_carlo.experiment(100.0), tmp_path / "ours",
                                 native_dir, traces=False)
            for output in ("IAE_y1", "IAE_y2"):
                expected = record.metrics[output[-2:]].IAE
                assert sample[scheme][output] == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_the_monte_carlo_command_takes_a_plant_fmu(foreign_fmu, native_dir, tmp_path,
                                                   dask_scheduler, capsys):
    import json

    from scenarios.studies import monte_carlo
    assert monte_carlo.main(["--samples", "1", "--stop-time", "20",
                             "--plant-fmu", str(foreign_fmu), "--fmu-names", *FOREIGN_NAMES,
                             "--scheduler", dask_scheduler, "--out", str(tmp_path),
                             "--fmus", str(native_dir)]) == 0
    metrics = json.loads((tmp_path / "ForeignPlant" / "monte_carlo" / "metrics.json").read_text())
    assert metrics["plant_fmu"] == str(foreign_fmu) and metrics["fmu_names"] == list(FOREIGN_NAMES)
    assert metrics["schemes"] == ["idob_fuzzy", "idob_mpc"]       # the default: with the Idobs
    with pytest.raises(SystemExit):
        monte_carlo.main(["--fmu-names", *FOREIGN_NAMES, "--out", str(tmp_path)])
    assert "--fmu-names belongs to --plant-fmu" in capsys.readouterr().err
