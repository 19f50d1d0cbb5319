"""The native FMUs in every host: the C test host, libcosim, ecos, and the FMI call fuzzer.

- ``tests/c_host/fmi_host.c`` with an empty environment (only ``PATH``), one
  instance, and two instances across a ``dlclose``/``dlopen`` of the binary (the
  library really is unmapped in between: nothing of an instance lives in it);
  an FMU state set back after such a reload and deserialized into a second
  instance; stale handles (a freed FMU state followed by a new one, another
  instance's state, a freed instance whose memory the host has reused with the
  instance's own first bytes, where the allocator lets it) refused from the
  layer's registry without reading them (a handle freed *before* a reload is
  the registry's documented limit: fmi2_layer.c, "handles"); instances created,
  stepped and freed on four threads at once give the single thread's numbers;
- libcosim (``libcosimpy``) and ecos (``ecospy``) run the ``.ssp`` of the Fig. 6
  loop on the native FMUs like the Jacobi master, within 1e-9;
- ``tests/fmi_fuzz.py``: random call sequences, no crash, no hang, no invalid call
  answered with fmi2OK, refused calls change nothing; some of its corrupted states
  (checksum repaired, tests/native_state.py) reach the native state parser.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description

from components.cosim import libcosim
from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.cosim.ssp import Experiment, write_ssp
from components.system import FIG6_EXCITATION, loop_parameters
from fmi_helpers import fmpy_outputs
from native_helpers import NATIVE, ROOT, check_host_modes, fmi_include, host_rows

STEPS, H = 40, 0.37
#: model -> (values set in initialization mode, Real outputs compared)
HOST_CASES = {
    "GrindingCircuit": ({"u1": 0.3, "u2": -0.2, "d_in1": 0.05, "d_out2": 0.01},
                        ["y1", "y2", "y1_meas", "y2_meas"]),
    "Idob": ({"u0": 0.4, "y": 0.1, "sample_time": 0.5}, ["u", "d_hat"]),
    "FuzzyPrefilter": ({"r": 1.0, "y": 0.2, "inference": 1}, ["u0"]),
    "Excitation": ({"r1_step_amplitude": 1.0, "r1_step_time": 3.0, "n1_noise_std": 0.01},
                   ["r1", "r2", "d_in1", "d_in2", "d_out1", "d_out2", "n1", "n2"]),
    "MpcPrefilter": ({"r1": 0.5, "r2": -0.2, "y1": 0.1, "sample_time": 1.0, "du_max": 0.05},
                     ["u01", "u02"]),                 # the QP at every sample
}


@pytest.fixture(scope="module")
def fmi_host(tmp_path_factory):
    """tests/c_host/fmi_host.c, compiled (warnings are errors)."""
    exe = tmp_path_factory.mktemp("fmi_host") / "fmi_host"
    command = [*os.environ.get("CC", "cc").split(), "-O1", "-Wall", "-Wextra", "-Werror",
               "-I", str(fmi_include()), str(ROOT / "tests" / "c_host" / "fmi_host.c"),
               "-o", str(exe), "-ldl"]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0 and not result.stderr, result.stderr
    return exe


def _host(fmi_host, fmu, unzipdir, settings, outputs, mode="single", guid=None):
    md = read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    args = ["-m", mode, "-n", str(STEPS), "-H", repr(H),
            "-o", ",".join(str(var[n].valueReference) for n in outputs)]
    for name, value in settings.items():
        args += ["-s", f"{var[name].type[0]}:{var[name].valueReference}={value!r}"]
    library = unzipdir / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return subprocess.run([str(fmi_host), str(library), str(unzipdir), guid or md.guid, *args],
                          env={"PATH": os.environ.get("PATH", "/usr/bin:/bin")},
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("name", NATIVE)
def test_c_host_with_an_empty_environment_and_a_reload(fmi_host, native, name):
    fmu, unzipdir = native[name]
    expected = fmpy_outputs(fmu, unzipdir, *HOST_CASES[name], STEPS, H)
    single = _host(fmi_host, fmu, unzipdir, *HOST_CASES[name])
    assert single.returncode == 0, single.stdout + single.stderr
    assert np.array_equal(host_rows(single.stdout), expected)
    reload = _host(fmi_host, fmu, unzipdir, *HOST_CASES[name], mode="reload")
    assert reload.returncode == 0, reload.stdout + reload.stderr
    assert "unloaded: yes" in reload.stdout          # the binary was unmapped in between
    for instance in ("A", "B"):
        assert np.array_equal(host_rows(reload.stdout, instance), expected)
    assert " 3 logStatusError" not in single.stdout + reload.stdout


@pytest.mark.parametrize("name", NATIVE)
def test_c_host_state_round_trip_and_stale_handles(fmi_host, native, name):
    fmu, unzipdir = native[name]
    expected = fmpy_outputs(fmu, unzipdir, *HOST_CASES[name], STEPS, H)
    for mode in ("state", "handles"):
        proc = _host(fmi_host, fmu, unzipdir, *HOST_CASES[name], mode=mode)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        check_host_modes(mode, proc.stdout, expected)
    if "glibc" in (os.confstr("CS_GNU_LIBC_VERSION") or ""):   # the host's malloc hit it
        assert "reused: yes" in proc.stdout, proc.stdout


def test_instances_on_four_threads_at_once(native):
    """The registry is locked: instances made, stepped and freed on threads agree."""
    import ctypes
    import threading
    from ctypes import byref, c_double, c_uint, c_void_p
    fmu, unzipdir = native["Idob"]
    md = read_model_description(str(fmu))
    lib = ctypes.CDLL(str(unzipdir / "binaries" / "linux64" / "Idob.so"))
    lib.fmi2Instantiate.restype = c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                    ctypes.c_char_p, c_void_p, ctypes.c_int, ctypes.c_int]
    for f in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
              "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2GetFMUstate", "fmi2SetFMUstate",
              "fmi2FreeFMUstate", "fmi2FreeInstance"):
        getattr(lib, f).argtypes = None
    var = {v.name: v.valueReference for v in md.modelVariables}
    inputs, outputs = (c_uint * 2)(var["u0"], var["y"]), (c_uint * 2)(var["u"], var["d_hat"])

    def run(rounds, out):
        for r in range(rounds):
            c = c_void_p(lib.fmi2Instantiate(b"T", 1, md.guid.encode(), b"", None, 0, 0))
            lib.fmi2SetupExperiment(c, 0, c_double(0.0), c_double(0.0), 0, c_double(0.0))
            lib.fmi2EnterInitializationMode(c)
            lib.fmi2ExitInitializationMode(c)
            s, values = c_void_p(), (c_double * 2)()
            for k in range(20):
                lib.fmi2SetReal(c, inputs, 2, (c_double * 2)(0.1 * (k % 3), 0.05 * k))
                if k == 10:
                    lib.fmi2GetFMUstate(c, byref(s))
                lib.fmi2DoStep(c, c_double(0.5 * k), c_double(0.5), 1)
            status = lib.fmi2SetFMUstate(c, s) + lib.fmi2FreeFMUstate(c, byref(s))
            lib.fmi2GetReal(c, outputs, 2, values)
            lib.fmi2FreeInstance(c)
            out.append((status, tuple(values)))

    alone = []
    run(1, alone)
    results = [[] for _ in range(4)]
    threads = [threading.Thread(target=run, args=(150, out)) for out in results]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert alone[0][0] == 0 and alone[0][1] != (0.0, 0.0)
    assert all(out == alone * 150 for out in results)


def test_c_host_is_refused_a_wrong_guid(fmi_host, native):
    fmu, unzipdir = native["FuzzyPrefilter"]
    wrong = "{00000000-0000-0000-0000-000000000000}"
    proc = _host(fmi_host, fmu, unzipdir, {}, ["u0"], guid=wrong)
    assert proc.returncode == 2 and "fmi2Instantiate = NULL" in proc.stdout, proc.stdout
    assert wrong in proc.stdout and read_model_description(str(fmu)).guid in proc.stdout


# -- libcosim and ecos: the Jacobi master ---------------------------------------------------
SIGNALS = ("plant.y1", "plant.y2", "idob1.u", "idob2.u", "fuzzy1.u0", "idob1.d_hat")
STOP, STEP = 300.0, 0.1


@pytest.fixture(scope="module")
def native_loop(native_dir, tmp_path_factory):
    """(system, .ssp, Jacobi master run) of the Fig. 6 loop on the native FMUs."""
    excitation = dict(FIG6_EXCITATION, r1_step_amplitude=0.02, r1_step_time=50.0)
    system = loop_system(native_dir, loop_parameters(alpha=(15.0, 15.0), excitation=excitation,
                                                     idob_extra={"order": 1}))
    archive = write_ssp(tmp_path_factory.mktemp("native_ssp") / "fig6.ssp", system,
                        Experiment(0.0, STOP, STEP))
    return system, archive, simulate(system, STEP, STOP, mode="jacobi")


def test_libcosim_runs_the_native_ssp_like_the_jacobi_master(native_loop):
    pytest.importorskip("libcosimpy")
    _, archive, jacobi = native_loop
    cosim = libcosim.run_ssp(archive, STEP, STOP, SIGNALS, isolated=True)
    errors = {name: float(np.max(np.abs(cosim[name] - jacobi[name][1:])))   # observed after
              for name in SIGNALS[:2]}                                       # each step
    print(f"libcosim: max |libcosim - jacobi master| = {max(errors.values()):.3g}")
    assert max(errors.values()) <= 1e-9, errors
    assert np.ptp(cosim[SIGNALS[0]]) > 0.01 and all(np.ptp(cosim[n]) > 0 for n in SIGNALS)


def test_ecos_runs_the_native_ssp_like_the_jacobi_master(native_loop):
    if importlib.util.find_spec("ecospy") is None:
        pytest.skip("ecospy is not installed")
    from components.cosim.ecos import run_ssp
    system, archive, jacobi = native_loop
    assert len(set(system.components.values())) == 4     # two instances of two files: reloads
    ecos = run_ssp(archive, STEP, STOP, list(SIGNALS), isolated=True)
    assert np.array_equal(ecos["time"], jacobi["time"])
    errors = {name: float(np.max(np.abs(ecos[name] - jacobi[name]))) for name in SIGNALS[:2]}
    print(f"ecos: max |ecos - jacobi master| = {max(errors.values()):.3g}")
    assert max(errors.values()) <= 1e-9, errors
    assert all(np.ptp(ecos[name]) > 0.0 for name in SIGNALS)      # no instance got stuck


# -- the FMI call fuzzer ------------------------------------------------------------------------
@pytest.mark.parametrize("name", NATIVE)
def test_random_call_sequences_on_the_native_fmus(native, request, name):
    from fmi_fuzz import fair_jobs, fuzz, report
    sequences = request.config.getoption("--fuzz-sequences")
    out = fuzz(name, native[name][1], seed=2, sequences=sequences, jobs=fair_jobs(2),
               timeout=60.0, shrink=10.0)
    print(report(out))
    assert out["sequences"] == sequences
    assert out["failures"] == 0, "\n" + report(out)
    assert out["parsed"] > 0      # corrupted states reached the item parser past the checksum
    assert not out["refused_valid"], "\n" + report(out)    # e.g. a state the FMU itself made
