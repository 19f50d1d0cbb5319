"""The four FMUs in a host that is not Python (tests/c_host/fmi_host.c).

The host is compiled with ``cc`` and run with an empty environment apart from
``PATH`` (like ``env -i PATH=$PATH``): no LD_PRELOAD, no PYTHONHOME or
PYTHONPATH. The FMU's loader must find and start the Python recorded in
``resources/python.cfg`` itself, and give the same numbers as FMPy.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from components.fmu import native, python_runtime
from fmi_helpers import fmpy_outputs
from native_helpers import compile_host, host_rows

ROOT = Path(__file__).resolve().parents[1]
STEPS, H = 30, 1.0
TOLERANCE = 1e-12

#: FMU -> (values set in initialization mode, Real outputs compared), by name
CASES = {
    "GrindingCircuit": ({"u1": 0.3, "u2": -0.2, "d_in1": 0.05, "d_out2": 0.01},
                        ["y1", "y2", "y1_meas", "y2_meas"]),
    "Idob": ({"u0": 0.4, "y": 0.1}, ["u", "d_hat"]),
    "FuzzyPrefilter": ({"r": 1.0, "y": 0.2}, ["u0"]),
    "Excitation": ({"r1_step_amplitude": 1.0, "r1_step_time": 3.0,
                    "d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.2,
                    "n1_noise_std": 0.01},
                   ["r1", "r2", "d_in1", "d_in2", "d_out1", "d_out2", "n1", "n2"]),
}
_LETTER = {"Real": "R", "Integer": "I", "Boolean": "B"}


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    """tests/c_host/fmi_host.c, compiled (warnings are errors)."""
    return compile_host(tmp_path_factory.mktemp("c_host") / "fmi_host", host="fmi_host")


def run_host(c_host, fmu, unzipdir, *args, guid=None, **env):
    """Run the C host with only PATH (and `env`) in its environment."""
    md = read_model_description(str(fmu))
    library = Path(unzipdir) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    proc = subprocess.run([str(c_host), str(library), str(unzipdir), guid or md.guid, *args],
                          env={"PATH": os.environ.get("PATH", "/usr/bin:/bin"), **env},
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode >= 0, f"killed by signal {-proc.returncode}: {proc.stdout}"
    return proc


def host_arguments(fmu, settings, outputs, mode="single"):
    md = read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    args = ["-m", mode, "-n", str(STEPS), "-H", repr(H)]
    for name, value in settings.items():
        args += ["-s", f"{_LETTER[var[name].type]}:{var[name].valueReference}={value!r}"]
    return args + ["-o", ",".join(str(var[n].valueReference) for n in outputs)]


@pytest.fixture(scope="session")
def reference(extracted):
    return {name: fmpy_outputs(*extracted[name], *CASES[name], STEPS, H) for name in CASES}


def assert_close(actual, expected):
    assert actual.shape == expected.shape, (actual.shape, expected.shape)
    assert np.max(np.abs(actual - expected)) <= TOLERANCE


def test_c_sources_compile_without_warnings(tmp_path):
    base = native._base_command(python=True)
    for source, extra in ((native.BRIDGE_SOURCE, []),
                          (native.LOADER_SOURCE, ['-DIDOBFUZZY_BRIDGE_FILE="b.so"',
                                                  '-DIDOBFUZZY_PY_VERSION="3.11"'])):
        result = subprocess.run([*base, "-Werror", *extra, str(source), "-o",
                                 str(tmp_path / "out.so")], capture_output=True, text=True)
        assert result.returncode == 0 and not result.stderr, result.stderr


def test_python_runtime_cli_writes_the_running_python(tmp_path):
    out = subprocess.run([sys.executable, "-m", "components.fmu.python_runtime"],
                         capture_output=True, text=True, cwd=ROOT, check=True).stdout
    config = python_runtime.parse_config(out)
    assert config == python_runtime.runtime_config()
    # the copy shipped in every FMU runs as a plain script from anywhere
    script = tmp_path / "write_python_cfg.py"
    shutil.copy(python_runtime.__file__, script)
    alone = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                           cwd=tmp_path, check=True).stdout
    assert python_runtime.parse_config(alone) == config
    numpy_dir = str(Path(np.__file__).resolve().parents[1])
    assert numpy_dir in config["path"] and str(ROOT) not in config["path"]
    assert Path(config["libpython"]).is_file() and config["home"] == sys.base_prefix
    with pytest.raises(ValueError, match="expected one of"):
        python_runtime.parse_config("libpython /x\n")


@pytest.mark.parametrize("name", list(CASES))
def test_c_host_equals_fmpy(c_host, extracted, reference, name):
    fmu, unzipdir = extracted[name]
    proc = run_host(c_host, fmu, unzipdir, *host_arguments(fmu, *CASES[name]))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert " 3 logStatusError" not in proc.stdout, proc.stdout
    assert_close(host_rows(proc.stdout, "A"), reference[name])


@pytest.mark.parametrize("name", list(CASES))
def test_c_host_reload_keeps_instances(c_host, extracted, reference, name):
    """A, dlclose, dlopen, B; both stepped through the reloaded library (ecos)."""
    fmu, unzipdir = extracted[name]
    proc = run_host(c_host, fmu, unzipdir, *host_arguments(fmu, *CASES[name], mode="reload"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "unloaded: yes" in proc.stdout  # the binary really was unmapped in between
    for instance in ("A", "B"):
        assert_close(host_rows(proc.stdout, instance), reference[name])


def test_c_host_refuses_freed_unknown_and_null_handles(c_host, extracted):
    fmu, unzipdir = extracted["Idob"]
    proc = run_host(c_host, fmu, unzipdir, "-m", "stale")
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr
    status = dict(re.findall(r"^status (.+) = (\d+)$", out, re.M))
    assert status == {"fmi2DoStep(unknown, no instance yet)": "3", "fmi2DoStep(freed A)": "3",
                      "fmi2DoStep(unknown)": "3", "fmi2DoStep(NULL)": "3", "fmi2DoStep(B)": "0"}
    # the freed handle is logged through A's own logger, even after the reload
    assert re.search(r"^LOG A 3 logStatusError: fmi2DoStep: instance 'A' .* already freed", out,
                     re.M), out
    assert re.search(r"^LOG B 3 logStatusError: fmi2DoStep: unknown component", out, re.M), out
    assert re.search(r"^LOG B 3 logStatusError: fmi2DoStep: NULL component", out, re.M), out
    assert re.search(r"^LOG A 3 logStatusError: fmi2FreeInstance: instance 'A' .* already freed",
                     out, re.M), out


def test_c_host_refuses_a_wrong_guid(c_host, extracted):
    fmu, unzipdir = extracted["FuzzyPrefilter"]
    guid = read_model_description(str(fmu)).guid
    proc = run_host(c_host, fmu, unzipdir, guid="{00000000-0000-0000-0000-000000000000}")
    assert proc.returncode == 2 and "fmi2Instantiate = NULL" in proc.stdout, proc.stdout
    assert "{00000000-0000-0000-0000-000000000000}" in proc.stdout and guid in proc.stdout


def write_config(target: Path, **changes) -> Path:
    """The running Python's config with some entries changed."""
    config = {**python_runtime.runtime_config(), **changes}
    target.write_text(python_runtime.config_text(config))
    return target


def test_c_host_reports_a_missing_libpython(c_host, extracted, tmp_path):
    fmu, unzipdir = extracted["Excitation"]
    missing = tmp_path / "gone" / "libpython3.11.so.1.0"
    config = write_config(tmp_path / "python.cfg", libpython=str(missing))
    proc = run_host(c_host, fmu, unzipdir, IDOBFUZZY_PYTHON=str(config))
    assert proc.returncode == 2 and "fmi2Instantiate = NULL" in proc.stdout, proc.stdout
    line = next(x for x in proc.stdout.splitlines() if x.startswith("LOG A 3"))
    assert f"libpython {missing}" in line and "is missing" in line, line
    assert "IDOBFUZZY_PYTHON" in line and "write_python_cfg.py" in line, line


def test_c_host_recorded_python_unusable_then_env_var(c_host, extracted, reference, tmp_path):
    """The FMU's own python.cfg is broken; IDOBFUZZY_PYTHON points at a good one."""
    fmu, original = extracted["Idob"]
    unzipdir = Path(shutil.copytree(original, tmp_path / "Idob copy"))
    recorded = unzipdir / "resources" / "python.cfg"
    site = [p for p in python_runtime.runtime_config()["path"] if "site-packages" in p]
    write_config(recorded, path=[p for p in python_runtime.runtime_config()["path"]
                                 if p not in site])
    proc = run_host(c_host, fmu, unzipdir)
    assert proc.returncode == 2 and "fmi2Instantiate = NULL" in proc.stdout, proc.stdout
    assert "numpy is not importable in the Python this FMU started" in proc.stdout, proc.stdout
    assert "IDOBFUZZY_PYTHON" in proc.stdout

    recorded.write_text("version=3.11\n")
    proc = run_host(c_host, fmu, unzipdir)
    assert proc.returncode == 2 and "has no 'libpython=' line" in proc.stdout, proc.stdout

    good = tmp_path / "good.cfg"
    good.write_text(subprocess.run([sys.executable, "-m", "components.fmu.python_runtime"],
                                   capture_output=True, text=True, check=True,
                                   cwd=ROOT).stdout)
    proc = run_host(c_host, fmu, unzipdir, *host_arguments(fmu, *CASES["Idob"]),
                    IDOBFUZZY_PYTHON=str(good))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert_close(host_rows(proc.stdout, "A"), reference["Idob"])


SIGNAL_PROBE = '''
import signal
import subprocess  # noqa: F401  (imports signal too)

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


def caught(number):
    """1.0 if this process has a handler for signal `number` (/proc/self/status)."""
    for line in open("/proc/self/status"):
        if line.startswith("SigCgt:"):
            return float(int(line.split()[1], 16) >> (number - 1) & 1)
    return -1.0


class SignalProbe(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.sigint_caught = caught(signal.SIGINT)
        self.register_variable(Real("sigint_caught", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.sigint_caught = caught(signal.SIGINT)
        return True
'''


def test_c_host_keeps_its_sigint(c_host, tmp_path):
    """The embedded Python installs no signal handler, even when the slave imports signal."""
    from pythonfmu import FmuBuilder

    from fmpy import extract
    source = tmp_path / f"signal_probe_{tmp_path.name}.py".replace("-", "_")
    source.write_text(SIGNAL_PROBE)
    fmu = Path(FmuBuilder.build_FMU(source, dest=tmp_path))
    sys.modules.pop(source.stem, None)
    native.install_bridge(fmu)
    unzipdir = extract(str(fmu), unzipdir=str(tmp_path / "u"))
    proc = run_host(c_host, fmu, unzipdir, "-n", "2", "-o", "0")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert host_rows(proc.stdout, "A").tolist() == [[1, 1.0, 0.0], [2, 2.0, 0.0]]
