"""Helpers of the native-FMU tests (tests/test_native*.py; their fixtures are in conftest.py)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NATIVE = ["GrindingCircuit", "Idob", "FuzzyPrefilter", "Excitation", "MpcPrefilter"]
#: the variables of the plant FMU of tests/foreign_plant/ (conftest ``foreign_fmu``) for
#: u1 u2 y1 y2
FOREIGN_NAMES = ("ore_feed", "water", "particle_size", "circulating_load")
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


#: what ``-m handles`` of the C hosts (tests/c_host/host_common.h, run_handles) must print:
#: every stale, foreign or NULL handle refused (3), the live ones accepted (0)
STALE_HANDLES = {
    "new state is the freed handle": "0", "fmi2SetFMUstate(freed state)": "3",
    "fmi2FreeFMUstate(freed state)": "3", "fmi2SetFMUstate(new state)": "0",
    "fmi2SetFMUstate(B, A's state)": "3", "fmi2SetFMUstate(NULL state)": "3",
    "fmi2DoStep(freed A)": "3", "fmi2SetFMUstate(B, freed A's state)": "3",
    "fmi2DoStep(NULL)": "3", "fmi2SetFMUstate(B, own state)": "0"}


def check_host_modes(mode: str, stdout: str, rows: np.ndarray) -> None:
    """The output of a C host's ``-m mode`` against ``rows``, instance A's outputs alone.

    reload: A and B as ``rows``; state: A as ``rows``, and its second half again after
    the reload from A's state (R) and in B from the serialized state (B); handles:
    :data:`STALE_HANDLES`, the freed instance refused through its own logger.
    """
    import re
    assert "done" in stdout, stdout
    if mode in ("reload", "state"):
        assert "unloaded: yes" in stdout
        assert np.array_equal(host_rows(stdout, "A"), rows)
    if mode == "reload":
        assert np.array_equal(host_rows(stdout, "B"), rows)
    if mode == "state":
        for replay in ("R", "B"):
            assert np.array_equal(host_rows(stdout, replay), rows[len(rows) // 2:])
    if mode == "handles":
        assert dict(re.findall(r"^status (.+) = (\d+)$", stdout, re.M)) == STALE_HANDLES
        assert re.search(r"^LOG A 3 logStatusError: fmi2DoStep: instance 'A' .* already "
                         r"freed", stdout, re.M), stdout
