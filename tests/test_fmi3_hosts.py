"""The FMI 3.0 FMUs in every FMI 3 host we can reach, each against its FMI 2.0 twin (issue 18).

- ``tests/c_host/fmi3_host.c`` with an empty environment (only ``PATH``): one
  instance, two across a ``dlclose``/``dlopen`` of the binary, an FMU state set
  back after the reload and deserialized into a second instance; every
  ``fmi3DoStep``'s flags checked by the host; the rows equal the FMI 2 twin's in
  ``tests/c_host/native_host.c`` bit for bit;
- (slow) the x86_64-windows binaries under wine64 in a Windows build of the same
  host, within 1e-12 of the x86_64-linux ones;
- (slow) the Linux binary rebuilt with ``cc`` from an unzipped copy of the FMU, driven
  by its ``sources/buildDescription.xml`` (read by FMPy), gives the same bits;
- (slow) ecos (``ecospy``, FMI 3 through fmi4c) runs the ``.ssp`` of the Fig. 6 loop
  on the FMI 3 FMUs like the FMI 2 ``.ssp``, bit for bit, and like the Jacobi master;
- (slow) the seeded call-sequence fuzzer on the FMI 3 state machine
  (tests/fmi_fuzz.py), 500 sequences per FMU.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.model_description import read_build_description

from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.cosim.ssp import Experiment, write_ssp
from components.system import FIG6_EXCITATION, loop_parameters
from native_helpers import NATIVE, compile_host, host_rows

STEPS, H = 40, 0.37
#: model -> (values set in initialization mode, Real outputs printed)
CASES = {
    "GrindingCircuit": ({"u1": 0.3, "u2": -0.2, "d_in1": 0.05, "d_out2": 0.01,
                         "g12_delay": 1.23}, ["y1", "y2", "y1_meas", "y2_meas"]),
    "Idob": ({"u0": 0.4, "y": 0.1, "sample_time": 0.5, "order": 2, "enabled": True},
             ["u", "d_hat"]),
    "FuzzyPrefilter": ({"r": 1.0, "y": 0.2, "sample_time": 0.6, "inference": 1}, ["u0"]),
    "Excitation": ({"r1_step_amplitude": 1.0, "r1_step_time": 3.0, "n1_noise_std": 0.01,
                    "d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.2},
                   ["r1", "d_in1", "n1", "n2"]),
    "MpcPrefilter": ({"r1": 0.5, "y2": 0.1, "sample_time": 1.0, "u_min": -0.2,
                      "du_max": 0.05}, ["u01", "u02"]),
}
_LETTER = {"Real": "R", "Float64": "R", "Integer": "I", "Int32": "I", "Boolean": "B"}
ENV = {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}


def host_arguments(fmu, settings, outputs, mode="single") -> list[str]:
    """TOKEN (or GUID) and the options of the C hosts for ``fmu``."""
    md = read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    args = [md.guid, "-m", mode, "-n", str(STEPS), "-H", repr(H)]
    for name, value in settings.items():
        value = int(value) if isinstance(value, bool) else value
        args += ["-s", f"{_LETTER[var[name].type]}:{var[name].valueReference}={value!r}"]
    return args + ["-o", ",".join(str(var[n].valueReference) for n in outputs)]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """(fmi3_host, native_host) compiled for Linux."""
    folder = tmp_path_factory.mktemp("fmi3_hosts")
    return (compile_host(folder / "fmi3_host", host="fmi3_host"),
            compile_host(folder / "native_host"))


def _run(host, library, args, **options):
    proc = subprocess.run([str(host), str(library), *args], env=ENV, capture_output=True,
                          text=True, timeout=120, **options)
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stdout[-3000:] + proc.stderr
    assert " 3 logStatusError" not in proc.stdout, proc.stdout
    return proc.stdout


@pytest.fixture(scope="module")
def fmi2_rows(hosts, native):
    """model -> the FMI 2 twin's rows in native_host (one instance)."""
    return {name: host_rows(_run(hosts[1], native[name][1] / "binaries" / "linux64" /
                                 f"{name}.so", host_arguments(native[name][0], *CASES[name])))
            for name in NATIVE}


@pytest.mark.parametrize("name", NATIVE)
def test_c_host_with_an_empty_environment_a_reload_and_states(hosts, fmi3, fmi2_rows, name):
    fmu, unzipdir = fmi3[name]
    library = unzipdir / "binaries" / "x86_64-linux" / f"{name}.so"
    expected = fmi2_rows[name]
    assert expected.shape == (STEPS, 2 + len(CASES[name][1])) and np.ptp(expected[:, 2:]) > 0
    single = _run(hosts[0], library, host_arguments(fmu, *CASES[name]))
    assert np.array_equal(host_rows(single), expected)
    reload = _run(hosts[0], library, host_arguments(fmu, *CASES[name], mode="reload"))
    assert "unloaded: yes" in reload                  # the binary was unmapped in between
    for instance in ("A", "B"):
        assert np.array_equal(host_rows(reload, instance), expected)
    state = _run(hosts[0], library, host_arguments(fmu, *CASES[name], mode="state"))
    assert "unloaded: yes" in state and np.array_equal(host_rows(state, "A"), expected)
    for replay in ("R", "B"):
        assert np.array_equal(host_rows(state, replay), expected[STEPS // 2:])


def _wine() -> str | None:
    return shutil.which("wine64") or shutil.which("wine")


@pytest.mark.slow
def test_windows_binaries_under_wine_equal_the_linux_ones(hosts, fmi3, tmp_path):
    wine = _wine()
    if wine is None:
        pytest.skip("wine64 is not installed (.ci/run installs it: apt-get install -y wine64)")
    windows_host = compile_host(tmp_path / "fmi3_host.exe", windows=True, host="fmi3_host")
    env = {**ENV, "HOME": os.environ.get("HOME", "/root"), "WINEDEBUG": "-all"}
    report = []
    for name in NATIVE:
        fmu, unzipdir = fmi3[name]
        args = host_arguments(fmu, *CASES[name], mode="reload")
        linux = _run(hosts[0], unzipdir / "binaries" / "x86_64-linux" / f"{name}.so", args)
        windows = subprocess.run([wine, str(windows_host), f"binaries\\x86_64-windows\\{name}.dll",
                                  *args], cwd=unzipdir, env=env, capture_output=True, text=True,
                                 timeout=300)
        assert windows.returncode == 0 and "done" in windows.stdout, \
            windows.stdout[-2000:] + windows.stderr[-2000:]
        assert "unloaded: yes" in windows.stdout
        for instance in ("A", "B"):
            a, b = host_rows(linux, instance), host_rows(windows.stdout, instance)
            assert a.shape == b.shape == (STEPS, 2 + len(CASES[name][1]))
            error = float(np.max(np.abs(a - b)))
            assert error <= 1e-12, (name, instance, error)
        report.append(f"{name}: max |x86_64-windows - x86_64-linux| = {error:.3g}, "
                      f"equal bits {np.mean(a == b):.1%}")
    print("\n".join(report))


@pytest.mark.slow
@pytest.mark.parametrize("name", NATIVE)
def test_the_linux_binary_rebuilt_from_the_build_description_gives_the_same_bits(
        hosts, fmi3, name, tmp_path):
    fmu, _ = fmi3[name]
    unzipdir = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzipdir)
    shipped = unzipdir / "binaries" / "x86_64-linux" / f"{name}.so"
    original = _run(hosts[0], shipped, host_arguments(fmu, *CASES[name]))
    shutil.rmtree(unzipdir / "binaries")
    (configuration,) = read_build_description(str(unzipdir))      # FMPy reads it
    (files,) = configuration.sourceFileSets
    assert files.language == "C99" and configuration.modelIdentifier == name
    sources = unzipdir / "sources"
    rebuilt = tmp_path / f"{name}.so"
    # -O0: quicker to build, and the same bits (IEEE arithmetic, no contraction in C99 mode)
    command = ["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O0", "-shared", "-fPIC",
               *[f"-I{sources / d}" for d in files.includeDirectories],
               *[f"-D{d.name}={d.value}" for d in files.preprocessorDefinitions],
               *files.sourceFiles, "-o", str(rebuilt), "-lm"]
    result = subprocess.run(command, cwd=sources, capture_output=True, text=True, env=ENV)
    assert result.returncode == 0 and not result.stderr, result.stderr
    again = _run(hosts[0], rebuilt, host_arguments(fmu, *CASES[name]))
    assert np.array_equal(host_rows(again), host_rows(original))


SIGNALS = ("plant.y1", "plant.y2", "idob1.u", "idob2.u", "fuzzy1.u0", "idob1.d_hat")
STOP, STEP = 200.0, 0.1


@pytest.mark.slow
def test_ecos_runs_the_fmi3_ssp_like_the_fmi2_one(native_dir, fmi3_dir, tmp_path):
    if importlib.util.find_spec("ecospy") is None:
        pytest.skip("ecospy is not installed")
    from components.cosim.ecos import run_ssp
    excitation = dict(FIG6_EXCITATION, r1_step_amplitude=0.02, r1_step_time=50.0)
    parameters = loop_parameters(alpha=(15.0, 15.0), excitation=excitation,
                                 idob_extra={"order": 1})
    runs = {}
    for label, folder in (("fmi2", native_dir), ("fmi3", fmi3_dir)):
        system = loop_system(folder, parameters)
        archive = write_ssp(tmp_path / f"{label}.ssp", system, Experiment(0.0, STOP, STEP))
        runs[label] = run_ssp(archive, STEP, STOP, list(SIGNALS), isolated=True)
    jacobi = simulate(loop_system(fmi3_dir, parameters), STEP, STOP, mode="jacobi")
    for signal in SIGNALS:
        assert np.array_equal(runs["fmi3"][signal], runs["fmi2"][signal]), signal
        assert np.ptp(runs["fmi3"][signal]) > 0.0                  # no instance got stuck
    errors = [float(np.max(np.abs(runs["fmi3"][n] - jacobi[n]))) for n in SIGNALS[:2]]
    print(f"ecos FMI 3: max |ecos - jacobi master| = {max(errors):.3g}")
    assert max(errors) <= 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("name", NATIVE)
def test_random_call_sequences_on_the_fmi3_state_machine(fmi3, request, name):
    from fmi_fuzz import fair_jobs, fuzz, report
    sequences = request.config.getoption("--fuzz-sequences")
    out = fuzz(name, fmi3[name][1], seed=3, sequences=sequences, jobs=fair_jobs(2),
               timeout=60.0, shrink=10.0)
    text = report(out)
    print(text)
    assert out["sequences"] == sequences
    assert out["failures"] == 0, "\n" + text
    assert not out["refused_valid"], "\n" + text
    assert out["parsed"] > 0        # corrupted states reached the item parser past the checksum
    assert out["refused"] > sequences      # and the FMI 3 calls it has not were refused
