"""Helpers of the native-FMU tests (tests/test_native*.py; their fixtures are in conftest.py)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NATIVE = ["GrindingCircuit", "Idob", "FuzzyPrefilter", "Excitation"]
SUFFIX = {"linux64": ".so", "win64": ".dll", "darwin64": ".dylib"}

#: every function of the FMI 2.0 co-simulation API (common functions included)
FMI2_CS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal",
    "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger",
    "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}
#: what every FMU binary of the project exports: the FMI functions and the work counter
#: ``idobfuzzy_work`` (components/runtime/work.py) that the tests read
EXPORTS = FMI2_CS | {"idobfuzzy_work"}


def fmi_include() -> Path:
    from components.native.build import fmi_headers
    return fmi_headers()


def compile_host(output: Path, windows: bool = False, host: str = "native_host") -> Path:
    """``tests/c_host/<host>.c`` for Linux (cc) or Windows (zig cc), warnings as errors.

    ``native_host`` is portable; ``fmi_host`` (the Python FMUs' host) is Linux only.
    """
    source = ROOT / "tests" / "c_host" / f"{host}.c"
    flags = ["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-I", str(fmi_include())]
    if windows:          # the binaries' own way: UCRT import libraries and win_crt.c
        from components.native.toolchain import run_steps, windows_steps
        try:
            run_steps(windows_steps([str(source)], flags, [], executable=True), output.parent,
                      output)
        except RuntimeError as error:
            raise AssertionError(str(error)) from None
        return output
    command = [*os.environ.get("CC", "cc").split(), "-D_DEFAULT_SOURCE", *flags, str(source),
               "-o", str(output), "-ldl"]
    result = subprocess.run(command, capture_output=True, text=True, cwd=output.parent)
    assert result.returncode == 0 and not result.stderr, result.stderr
    return output


def host_rows(stdout: str, instance: str = "A") -> np.ndarray:
    """The ``OUT <instance> k t values...`` lines of a host's output."""
    rows = [line.split()[2:] for line in stdout.splitlines() if line.startswith(f"OUT {instance} ")]
    return np.array(rows, dtype=float)
