"""SSP archives: round trip, schema, and the same loop in libcosim and fmpy.ssp."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from components.cosim import libcosim
from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.cosim.ssp import LIBCOSIM_SERIAL, Experiment, fmpy_parameter_set, write_ssp
from components.cosim.ssp_read import read_ssp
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
    cosim = libcosim.run_ssp(path, 0.1, 300.0, SIGNALS, isolated=True)
    jacobi = simulate(system, 0.1, 300.0, mode="jacobi")
    # libcosim observes after each step: rows are t = 0.1 ... 300
    assert list(cosim["time"]) == list(jacobi["time"][1:])
    for name in SIGNALS:
        assert np.max(np.abs(cosim[name] - jacobi[name][1:])) <= 1e-9, name
    assert np.ptp(cosim[SIGNALS[0]]) > 0.01


def test_a_serial_archive_round_trips_and_libcosim_gives_the_pool_s_numbers(fig6_archive,
                                                                            tmp_path):
    """numWorkerThreads = 0 (what the scenarios write) is read back and changes no number."""
    pytest.importorskip("libcosimpy")
    system, pooled = fig6_archive
    serial = write_ssp(tmp_path / "serial.ssp", system,
                       Experiment(0.0, 300.0, 0.1, LIBCOSIM_SERIAL))
    assert read_ssp(serial, tmp_path / "back")[1] == Experiment(0.0, 300.0, 0.1, 0)
    from fmpy.ssp.ssd import read_ssd
    read_ssd(str(serial), validate=True)        # the OSP attribute keeps the archive valid
    with zipfile.ZipFile(serial) as archive:
        assert b'numWorkerThreads="0"' in archive.read("SystemStructure.ssd")
    runs = [libcosim.run_ssp(path, 0.1, 60.0, SIGNALS, isolated=True)
            for path in (pooled, serial)]
    assert all(np.array_equal(runs[0][n], runs[1][n]) for n in SIGNALS)


@pytest.mark.parametrize("threads", [-1, 1.5, True, "2"])
def test_an_experiment_refuses_a_worker_thread_count_that_is_not_a_count(threads):
    with pytest.raises(ValueError, match="worker_threads must be None or an int >= 0"):
        Experiment(0.0, 1.0, 0.1, threads)


def test_libcosim_names_a_signal_the_archive_lacks(fig6_archive):
    pytest.importorskip("libcosimpy")
    from components.runtime.errors import LibcosimError
    with pytest.raises(LibcosimError, match="has no variable plant.nothing"):
        libcosim.run_ssp(fig6_archive[1], 0.1, 1.0, ["plant.nothing"], isolated=True)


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


# -- read_ssp as a safe reader ------------------------------------------------------
def _rewritten(source, target, ssd_edit=None, extra=()):
    """A copy of archive ``source`` with its SSD text edited and extra members added."""
    import zipfile
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for info in old.infolist():
            data = old.read(info)
            if info.filename == "SystemStructure.ssd" and ssd_edit:
                data = ssd_edit(data.decode()).encode()
            new.writestr(info, data)
        for name, data in extra:
            new.writestr(name, data)
    return target


def _first_alpha(text: str, replacement: str) -> str:
    start = text.index('<ssv:Parameter name="alpha">')
    end = text.index("</ssv:Parameter>", start)
    return text[:start] + f'<ssv:Parameter name="alpha">{replacement}' + text[end:]


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('source="resources/Idob.fmu"', 'source="/abs/Idob.fmu"', 1),
     "component idob1: source '/abs/Idob.fmu' points outside the archive"),
    (lambda t: t.replace('source="resources/Idob.fmu"', 'source="../Idob.fmu"', 1),
     "component idob1: source '../Idob.fmu' points outside the archive"),
    (lambda t: t.replace('source="resources/Idob.fmu"', 'source="resources/None.fmu"', 1),
     "source 'resources/None.fmu' is not in the archive"),
    (lambda t: _first_alpha(t, '<ssv:Boolean value="true" />'),
     "component idob1: parameter 'alpha' is a Real, but the binding is ssv:Boolean = 'true'"),
    (lambda t: _first_alpha(t, '<ssv:Real value="fifteen" />'),
     "component idob1: parameter 'alpha': 'fifteen' is not an ssv:Real literal"),
    (lambda t: _first_alpha(t, "<ssv:Real />"),
     "parameter 'alpha': the ssv:Real element has no value attribute"),
    (lambda t: t.replace('name="alpha"', 'name="beta"', 1),
     "component idob1: parameter 'beta' is not a parameter of resources/Idob.fmu"),
    (lambda t: t.replace('<ssd:Connector name="u0"', '<ssd:Connector name="u9"', 1),
     "connector 'u9' is not a variable"),
    (lambda t: t.replace('startTime="0.0"', 'startTime="soon"'),
     "DefaultExperiment startTime = 'soon' is not a number"),
    (lambda t: t.replace('baseStepSize="0.1"', 'baseStepSize="0.1" numWorkerThreads="-1"'),
     "FixedStepAlgorithm numWorkerThreads = '-1' is not a whole number >= 0"),
])
def test_read_ssp_refuses_a_bad_archive_naming_the_element(fig6_archive, tmp_path, edit,
                                                           message):
    bad = _rewritten(fig6_archive[1], tmp_path / "bad.ssp", edit)
    with pytest.raises(ValueError) as info:
        read_ssp(bad, tmp_path / "out")
    assert message in str(info.value)


@pytest.mark.parametrize("member", ["/etc/evil.txt", "../evil.txt", "resources/../../evil.txt"])
def test_read_ssp_never_writes_outside_its_folder(fig6_archive, tmp_path, member):
    bad = _rewritten(fig6_archive[1], tmp_path / "bad.ssp", extra=[(member, b"x")])
    with pytest.raises(ValueError, match="points outside the archive"):
        read_ssp(bad, tmp_path / "a" / "out")
    assert not (tmp_path / "evil.txt").exists() and not (tmp_path / "a" / "evil.txt").exists()


def test_read_ssp_caps_the_extracted_size(fig6_archive, tmp_path):
    from components.cosim.ssp_read import MAX_TOTAL_BYTES
    assert MAX_TOTAL_BYTES == 200 * 1024 * 1024
    with pytest.raises(ValueError, match="more than the cap of 100000"):
        read_ssp(fig6_archive[1], tmp_path / "out", max_bytes=100_000)
    assert not (tmp_path / "out" / "resources").exists()


def test_read_ssp_does_not_follow_symlinks(fig6_archive, tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    target = tmp_path / "out"
    target.mkdir()
    (target / "resources").symlink_to(outside, target_is_directory=True)
    with pytest.raises(ValueError, match="is a symlink"):
        read_ssp(fig6_archive[1], target)
    assert list(outside.iterdir()) == []
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    second = tmp_path / "out2"
    second.mkdir()
    (second / "SystemStructure.ssd").symlink_to(victim)
    with pytest.raises(ValueError, match="a symlink there is not followed"):
        read_ssp(fig6_archive[1], second)
    assert victim.read_text() == "keep"
