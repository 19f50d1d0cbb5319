"""The loop closed around a plant FMU from another toolchain (issue 17, item 3).

tests/foreign_plant/ is a hand-written FMI 2.0 plant FMU that shares no code with ours:
the paper's perturbed plant (our GrindingCircuit's defaults) under names of its own, with
no disturbance or noise inputs. :func:`components.system.foreign_plant_loop` builds our
WrappedPlant FMU around it (``v = u + d_in`` into it, ``y = yp + d_out``,
``y_meas = y + n``, inside one FMU: components/native/wrapper.c).

- Both outer loops, every excitation channel at once (set points, input sines, output
  steps, noise): the loop equals the same loop on our GrindingCircuit within 1e-9, in the
  master's Gauss-Seidel and Jacobi orders.
- A run of the runner keeps an ``.ssp`` that holds the WrappedPlant with the foreign FMU
  inside; libcosim reruns it as the same loop on our GrindingCircuit, within 1e-9, and so
  does ecos (both step Jacobi-fashion).
- The wrapper's FMU state holds the foreign plant's, and a step the foreign plant refuses
  changes nothing.
- A plant FMU the loop cannot take is refused before a run, naming the rule.
- A plant FMU that fails inside the wrapper: tests/test_wrapper.py.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from components.cosim import libcosim
from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.system import FIG6_EXCITATION, FUZZY_LOOP, MPC_LOOP, foreign_plant_loop, \
    loop_parameters
from fmi_helpers import Opened
from native_helpers import FOREIGN_NAMES
from scenarios.plant_setup import PAPER_SETUP
from scenarios.runner import Case, Experiment, run_case

EVERY_CHANNEL = {"r1_step_amplitude": 0.1, "r1_step_time": 0.0, "r2_step_amplitude": -0.05,
                 "r2_step_time": 60.0, "d_in1_sine_amplitude": 0.1,
                 "d_in1_sine_frequency": 0.01, "d_in2_sine_amplitude": 0.05,
                 "d_in2_sine_frequency": 0.02, "d_out1_step_amplitude": 0.05,
                 "d_out1_step_time": 100.0, "d_out2_step_amplitude": 0.05,
                 "d_out2_step_time": 150.0, "n1_noise_std": 0.002, "n2_noise_std": 0.002}
SIGNALS = ("plant.y1", "plant.y2", "plant.y1_meas", "plant.y2_meas", "idob1.u", "idob2.u")


@pytest.mark.parametrize("mode", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("base", [FUZZY_LOOP, MPC_LOOP], ids=["fuzzy", "mpc"])
def test_the_foreign_plant_loop_equals_the_grinding_circuit_loop(foreign_fmu, native_dir,
                                                                 base, mode):
    foreign = foreign_plant_loop(base, foreign_fmu, FOREIGN_NAMES)
    assert foreign.instances["plant"] == "WrappedPlant" and set(foreign.fmus) == {"plant"}
    ours = simulate(loop_system(native_dir, loop_parameters(excitation=EVERY_CHANNEL,
                                                           topology=base), base),
                    0.1, 300.0, mode=mode, progress=False)
    theirs = simulate(loop_system(native_dir, loop_parameters(excitation=EVERY_CHANNEL,
                                                             topology=foreign), foreign),
                      0.1, 300.0, mode=mode, progress=False)
    assert np.array_equal(ours["time"], theirs["time"])
    for name in SIGNALS:
        assert np.max(np.abs(theirs[name] - ours[name])) <= 1e-9, name
    assert np.ptp(ours["plant.y2"]) > 0.05 and np.ptp(ours["idob1.u"]) > 0.05


def test_a_kept_ssp_holds_the_foreign_fmu_and_reruns_in_libcosim_and_ecos(
        foreign_fmu, native_dir, tmp_path):
    pytest.importorskip("libcosimpy")
    from components.cosim import ecos
    foreign = foreign_plant_loop(FUZZY_LOOP, foreign_fmu, FOREIGN_NAMES)
    # no feedthrough input moves (no output steps, no noise): ecos reads the plant's outputs
    # after the inputs of t_k are set, and without them that is the Jacobi master's row k
    excitation = dict(FIG6_EXCITATION, r1_step_amplitude=0.1, r1_step_time=0.0)
    case = Case("foreign_fig6", "IDOB-FUZZY around a foreign plant",
                loop_parameters(excitation=excitation, topology=foreign), topology=foreign)
    record, _ = run_case(case, Experiment(200.0, 0.1, persistent=True), tmp_path, native_dir)
    assert record.error is None and record.stable
    archive = tmp_path / "foreign_fig6.ssp"
    with zipfile.ZipFile(archive) as ssp:
        assert "resources/ForeignPlant_wrapped.fmu" in ssp.namelist()     # names it
        ssp.extract("resources/ForeignPlant_wrapped.fmu", tmp_path)
    with zipfile.ZipFile(tmp_path / "resources" / "ForeignPlant_wrapped.fmu") as wrapped:
        assert "resources/plant/binaries/linux64/ForeignPlant.so" in wrapped.namelist()
    ours = simulate(loop_system(native_dir, loop_parameters(excitation=excitation)), 0.1, 200.0,
                    mode="jacobi", progress=False)
    cosim = libcosim.run_ssp(archive, 0.1, 200.0, SIGNALS, isolated=True)
    for name in SIGNALS:
        assert np.max(np.abs(cosim[name] - ours[name][1:])) <= 1e-9, name
    run = ecos.run_ssp(archive, 0.1, 200.0, ("plant.y1", "plant.y2"), isolated=True)
    for name in ("plant.y1", "plant.y2"):
        assert np.max(np.abs(run[name] - ours[name])) <= 1e-9, name
    assert np.ptp(ours["plant.y1"]) > 0.05


def test_the_wrapped_plants_state_holds_the_foreign_plants(foreign_fmu, tmp_path):
    from components.native.wrapper import wrapped_plant_fmu
    from fmpy import extract
    wrapped = wrapped_plant_fmu(foreign_fmu, FOREIGN_NAMES)
    o = Opened(wrapped, extract(str(wrapped), str(tmp_path / "w")), "wrapped")
    try:
        o.start(0.0)
        for k in range(100):
            o.set(u1=0.1, u2=-0.2 if k > 30 else 0.0, d_in1=0.05)
            o.fmu.doStep(0.1 * k, 0.1)
        saved = bytes(o.fmu.serializeFMUstate(o.fmu.getFMUstate()))
        later = []
        for k in range(100, 150):
            o.fmu.doStep(0.1 * k, 0.1)
            later.append(o.get("y1", "y2"))
        state = o.fmu.deSerializeFMUstate(saved)
        o.fmu.setFMUstate(state)
        o.fmu.freeFMUstate(state)
        again = []
        for k in range(100, 150):
            o.fmu.doStep(0.1 * k, 0.1)
            again.append(o.get("y1", "y2"))
        assert again == later and np.ptp(np.array(later)) > 1e-3
        before = o.get("y1", "y2")
        with pytest.raises(FMICallException):
            o.fmu.doStep(15.0, 0.05)             # the foreign plant's step is fixed: refused
        assert any("the step size changed" in t for t in o.texts())
        assert o.get("y1", "y2") == before
        o.fmu.doStep(15.0, 0.1)                  # and the run goes on where it was
    finally:
        o.close()


def test_the_reference_simulator_refuses_a_foreign_plant(foreign_fmu):
    from components.reference import simulate as reference_simulate
    foreign = foreign_plant_loop(FUZZY_LOOP, foreign_fmu, FOREIGN_NAMES)
    with pytest.raises(ValueError, match="not the FMUs of \\['plant'\\]"):
        reference_simulate({}, 0.1, 1.0, topology=foreign)


@pytest.mark.parametrize("names, message", [
    (("a", "b", "c"), "four different variables"), (("a", "a", "c", "d"), "four different"),
    (("ore_feed", "water", "size", "load"), "'size' \\(for y1\\) must be a Real output of "
                                           "the plant FMU; it is no variable of it"),
    (("particle_size", "water", "ore_feed", "circulating_load"),
     "'particle_size' \\(for u1\\) must be a Real input of the plant FMU; it is its Real "
     "output"),
])
def test_a_name_that_is_no_variable_of_its_kind_is_refused_before_a_run(foreign_fmu, names,
                                                                        message):
    with pytest.raises(ValueError, match=message):
        foreign_plant_loop(FUZZY_LOOP, foreign_fmu, names)


def _edited(fmu, folder, old: str, new: str):
    """A copy of ``fmu`` whose modelDescription has ``old`` replaced by ``new``."""
    copy = folder / fmu.name
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(copy, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "modelDescription.xml":
                assert old.encode() in data
                data = data.replace(old.encode(), new.encode())
            target.writestr(info, data)
    return copy


@pytest.mark.parametrize("old, new, message", [
    ('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"',
     "must get, set and serialize its state"),
    ('<Unknown index="4" dependencies=""/>\n    </Outputs>',
     '<Unknown index="4"/>\n    </Outputs>', "circulating_load declares no dependencies"),
    ('<Unknown index="4" dependencies=""/>\n    </Outputs>',
     '<Unknown index="4" dependencies="2"/>\n    </Outputs>',
     "circulating_load depends on \\['water'\\] at the same instant"),
    ('<Unknown index="4" dependencies=""/>\n    </Outputs>', '</Outputs>',
     "circulating_load declares no dependencies in <ModelStructure><Outputs>"),
    ('<Unknown index="4" dependencies=""/>\n    </InitialUnknowns>',
     '<Unknown index="4" dependencies="1"/>\n    </InitialUnknowns>',
     "circulating_load depends on \\['ore_feed'\\] at the same instant \\(<InitialUnknowns>\\)"),
    ('canSerializeFMUstate="true"', 'canSerializeFMUstate="true" '
     'canBeInstantiatedOnlyOncePerProcess="true"', "must allow several instances"),
    ('guid="{5f1c2a4e', 'guid="\\{5f1c2a4e', "guid .* printable ASCII without a quote"),
])
def test_a_plant_fmu_the_loop_cannot_take_is_refused_by_its_rule(foreign_fmu, tmp_path, old,
                                                                 new, message):
    with pytest.raises(ValueError, match=message):
        foreign_plant_loop(FUZZY_LOOP, _edited(foreign_fmu, tmp_path, old, new), FOREIGN_NAMES)


def test_a_missing_plant_fmu_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.fmu does not exist"):
        foreign_plant_loop(FUZZY_LOOP, tmp_path / "nothing.fmu")
    with pytest.raises(ValueError, match="is not a file"):
        foreign_plant_loop(FUZZY_LOOP, tmp_path)
    (tmp_path / "text.fmu").write_text("no zip")
    with pytest.raises(ValueError, match="text.fmu: not a readable FMU \\(BadZipFile"):
        foreign_plant_loop(FUZZY_LOOP, tmp_path / "text.fmu")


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
        assert "resources/ForeignPlant_wrapped.fmu" in ssp.namelist()   # the runs: around it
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
                alpha=(PAPER_SETUP.recommended[chosen.outer],) * 2,
                excitation=monte_carlo.EXCITATION, nominal=drawn),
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


def test_a_scenario_around_the_plant_fmu_equals_it_on_our_plant(foreign_fmu, fmu_dir,
                                                                tmp_path):
    """``idobfuzzy scenario step_output_disturbance --plant-fmu ...``: every case around the
    foreign plant equals the same case on our GrindingCircuit (its defaults are the foreign
    plant's equations), within 1e-9 on every recorded signal."""
    import json

    from scenarios.api import scenario_main
    from scenarios.paper import step_output_disturbance
    common = ["--fmus", str(fmu_dir), "--fmu-set", "native", "--stop-time", "50"]
    assert scenario_main(step_output_disturbance.build, [*common, "--out", str(tmp_path / "a"),
                                                         "--plant-fmu", str(foreign_fmu),
                                                         "--fmu-names", *FOREIGN_NAMES]) == 0
    assert scenario_main(step_output_disturbance.build,
                         [*common, "--out", str(tmp_path / "b")]) == 0
    theirs = tmp_path / "a" / "ForeignPlant" / "step_output_disturbance"
    ours = tmp_path / "b" / "step_output_disturbance"
    metrics = json.loads((theirs / "metrics.json").read_text())
    assert metrics["plant_fmu"] == str(foreign_fmu)
    assert metrics["fmu_names"] == list(FOREIGN_NAMES)
    from components.results import read_csv
    keys = sorted(metrics["cases"])
    assert keys and keys == sorted(json.loads((ours / "metrics.json").read_text())["cases"])
    for key in keys:
        assert metrics["cases"][key]["label"].endswith("around ForeignPlant")
        a, b = read_csv(theirs / f"{key}.csv"), read_csv(ours / f"{key}.csv")
        assert a.dtype.names == b.dtype.names and len(a) == len(b) == 501
        for name in a.dtype.names:
            assert np.max(np.abs(a[name] - b[name])) <= 1e-9, (key, name)


def test_the_alpha_sweep_around_the_plant_fmu_equals_it_on_our_plant(
        foreign_fmu, native_dir, tmp_path, dask_scheduler):
    from scenarios.studies import alpha_sweep
    common = dict(fmus=native_dir, alphas={"fuzzy": [4.0, 8.0]}, amplitudes=(alpha_sweep.SMALL,),
                  scheduler=dask_scheduler, stop=300.0, progress=False, outers=["fuzzy"])
    theirs = alpha_sweep.run_sweep(tmp_path / "a", plant_fmu=foreign_fmu,
                                   fmu_names=FOREIGN_NAMES, **common)
    ours = alpha_sweep.run_sweep(tmp_path / "b", **common)
    assert theirs["plant_fmu"] == str(foreign_fmu) and "not the plant FMU" in \
        theirs["predicted_for"]
    assert len(theirs["fuzzy"]["runs"]) == 2
    for a, b in zip(theirs["fuzzy"]["runs"], ours["fuzzy"]["runs"]):
        assert a["error"] is None and a["alpha"] == b["alpha"] and a["stable"] == b["stable"]
        assert a["IAE"] == pytest.approx(b["IAE"], rel=1e-9) and a["IAE"] > 0.0


def test_fmu_names_without_a_plant_fmu_are_refused(tmp_path, capsys):
    from scenarios.studies import alpha_sweep
    with pytest.raises(SystemExit):
        alpha_sweep.main(["--fmu-names", *FOREIGN_NAMES, "--out", str(tmp_path)])
    assert "--fmu-names belongs to --plant-fmu" in capsys.readouterr().err
