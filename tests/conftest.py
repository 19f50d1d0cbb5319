"""Shared fixtures and known answers for the test suite."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from components.runtime.plant import NOMINAL, REAL, ElementParameters


def sopdt_step(p: ElementParameters, t) -> np.ndarray:
    """Analytic unit-step response of K (zero s+1) e^{-delay s}/((T1 s+1)(T2 s+1)).

    Partial fractions of K (zero s + 1)/(s (T1 s + 1)(T2 s + 1)); handles
    T1 = T2, and one or both lags being zero.
    """
    tau = np.maximum(np.asarray(t, dtype=float) - p.delay, 0.0)
    K, z, T1, T2 = p.K, p.zero, p.T1, p.T2
    lags = sorted((T for T in (T1, T2) if T > 0.0), reverse=True)
    if not lags:
        y = np.full_like(tau, K)
    elif len(lags) == 1:
        (T,) = lags
        y = K * (1.0 - (T - z) / T * np.exp(-tau / T))
    elif T1 == T2:
        T = T1
        y = K * (1.0 - np.exp(-tau / T) * (1.0 + tau / T - z * tau / T**2))
    else:
        y = K * (1.0 - (T1 - z) / (T1 - T2) * np.exp(-tau / T1)
                 - (T2 - z) / (T2 - T1) * np.exp(-tau / T2))
    return np.where(np.asarray(t, dtype=float) >= p.delay, y, 0.0)


@pytest.fixture
def nominal():
    return dict(NOMINAL)


@pytest.fixture
def real():
    return dict(REAL)


@pytest.fixture
def fig6_excitation():
    """The Fig. 6 case: sinusoidal input disturbances 0.1 sin(0.01 t) on both inputs."""
    return {"d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.01,
            "d_in2_sine_amplitude": 0.1, "d_in2_sine_frequency": 0.01}


def relative_error(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))



ROOT = Path(__file__).resolve().parents[1]


def pytest_addoption(parser):
    parser.addoption("--fuzz-sequences", type=int, default=500,
                     help="random FMI call sequences per FMU in tests/test_fuzz.py (default 500)")


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """The four FMUs, built once per session by build_fmus.py in a fresh interpreter."""
    dest = tmp_path_factory.mktemp("fmus")
    result = subprocess.run([sys.executable, str(ROOT / "build_fmus.py"), "--dest", str(dest)],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    return dest


@pytest.fixture(scope="session")
def extracted(fmu_dir, tmp_path_factory):
    """model name -> (fmu path, extracted directory)."""
    from fmpy import extract
    out = {}
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        out[fmu.stem] = (fmu, Path(extract(str(fmu), unzipdir=str(
            tmp_path_factory.mktemp(fmu.stem)))))
    return out


@pytest.fixture
def open_fmu(extracted):
    """``open_fmu(model, instance)``: an instantiated FMU (tests/fmi_helpers.Opened), freed after."""
    from fmi_helpers import Opened
    opened = []

    def make(name, instance="instance", logging_on=False):
        fmu, unzipdir = extracted[name]
        o = Opened(fmu, unzipdir, instance, logging_on)
        opened.append(o)
        return o

    yield make
    for o in opened:
        o.close()


# -- the native FMUs (tests/test_native*.py) -------------------------------------------
@pytest.fixture(scope="session")
def native_dir(fmu_dir) -> Path:
    """The native FMUs, built by ``build_fmus.py`` beside the Python ones."""
    folder = fmu_dir / "native"
    from native_helpers import NATIVE
    assert sorted(p.stem for p in folder.glob("*.fmu")) == sorted(NATIVE + ["IdobFuzzyLoop"])
    return folder


@pytest.fixture(scope="session")
def native(native_dir, tmp_path_factory):
    """model name -> (native fmu path, extracted directory); the four blocks."""
    from fmpy import extract
    from native_helpers import NATIVE
    return {name: (native_dir / f"{name}.fmu", Path(extract(
        str(native_dir / f"{name}.fmu"), unzipdir=str(tmp_path_factory.mktemp(f"n_{name}")))))
        for name in sorted(NATIVE)}


@pytest.fixture
def open_native(native):
    """``open_native(model, instance)``: an instantiated native FMU, freed after."""
    from fmi_helpers import Opened
    opened = []

    def make(name, instance="instance", logging_on=False):
        o = Opened(*native[name], instance, logging_on)
        opened.append(o)
        return o

    yield make
    for o in opened:
        o.close()
