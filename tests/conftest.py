"""Shared fixtures and known answers for the test suite."""

from __future__ import annotations

import fcntl
import os
import pickle
import sys
from pathlib import Path

# the test processes keep the project's bytecode (__pycache__, not committed): with
# PYTHONDONTWRITEBYTECODE set, as some environments do, every process a test starts
# (xdist workers, fuzz and Dask workers, scenario runs) compiled the project again,
# about 2 s each
sys.dont_write_bytecode = False
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

# a pytest worker per core (pyproject: -n auto): BLAS threads on top of it only spin
# against each other (a 3 s test took 22 s of CPU); set before numpy starts them, and
# inherited by every process a test starts
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from components.runtime.plant import NOMINAL, REAL, ElementParameters  # noqa: E402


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
def shared_root(tmp_path_factory, worker_id) -> Path:
    """A folder that every pytest-xdist worker of this run shares (the base temp otherwise)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if worker_id != "master" else base


def once_per_run(root: Path, name: str, make):
    """``make(folder)`` once per test run, by whichever worker asks first; its result for all.

    ``folder`` (``root/name``) holds what ``make`` writes; the result is pickled
    beside it, under a file lock that the other workers wait on.
    """
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = root / f"{name}.pickle"
        if not done.is_file():
            folder = root / name
            folder.mkdir(exist_ok=True)
            part = root / f".{name}.{os.getpid()}.pickle"
            part.write_bytes(pickle.dumps(make(folder)))
            part.replace(done)
        return pickle.loads(done.read_bytes())


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """The FMUs of the sources as they are, built once by build_fmus.py and shared.

    Every pytest worker (``-n``) and every later run whose build inputs are
    unchanged reuses one build (:func:`shared_build.built_fmus`: a folder
    under ``build/test-fmus/`` named by the hash of every input, made under a
    file lock, its files read-only).
    """
    from shared_build import built_fmus
    return built_fmus()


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
    assert sorted(p.stem for p in folder.glob("*.fmu")) == sorted(NATIVE + ["IdobFuzzyLoop", "IdobMpcLoop"])
    return folder


def _extracted(folder: Path, prefix: str, tmp_path_factory) -> dict:
    """model name -> (fmu path, extracted directory) of every block of ``folder``."""
    from fmpy import extract
    from native_helpers import NATIVE
    return {name: (folder / f"{name}.fmu", Path(extract(
        str(folder / f"{name}.fmu"), unzipdir=str(tmp_path_factory.mktemp(f"{prefix}_{name}")))))
        for name in sorted(NATIVE)}


def _opener(fmus: dict):
    """``make(model, instance)``: an instantiated FMU of ``fmus``; all freed after."""
    from fmi_helpers import Opened
    opened = []

    def make(name, instance="instance", logging_on=False):
        o = Opened(*fmus[name], instance, logging_on)
        opened.append(o)
        return o

    yield make
    for o in opened:
        o.close()


@pytest.fixture(scope="session")
def native(native_dir, tmp_path_factory):
    """model name -> (native fmu path, extracted directory); the five blocks."""
    return _extracted(native_dir, "n", tmp_path_factory)


@pytest.fixture
def open_native(native):
    """``open_native(model, instance)``: an instantiated native FMU, freed after."""
    yield from _opener(native)


# -- the FMI 3.0 editions of the native FMUs (tests/test_fmi3*.py) ----------------------
@pytest.fixture(scope="session")
def fmi3_dir(fmu_dir) -> Path:
    """The FMI 3.0 FMUs, built by ``build_fmus.py`` into ``fmi3/`` beside the others."""
    folder = fmu_dir / "fmi3"
    from native_helpers import NATIVE
    assert sorted(p.stem for p in folder.glob("*.fmu")) == sorted(NATIVE)
    return folder


@pytest.fixture(scope="session")
def fmi3(fmi3_dir, tmp_path_factory):
    """model name -> (FMI 3.0 fmu path, extracted directory)."""
    return _extracted(fmi3_dir, "f3", tmp_path_factory)


@pytest.fixture
def open_fmi3(fmi3):
    """``open_fmi3(model, instance)``: an instantiated FMI 3.0 FMU, freed after."""
    yield from _opener(fmi3)


# -- analysis results that several tests check; a Dask cluster for a test's batches ----
@pytest.fixture(scope="session")
def fuzzy_predicted_alpha_min(shared_root) -> float:
    """``sampled_loop.predicted_alpha_min(0.1)``: the IDOB-FUZZY bound at the sweep's step.

    Computed once per test run (:func:`once_per_run`) for every test that checks it.
    """
    from components.analysis.sampled_loop import predicted_alpha_min
    return once_per_run(shared_root, "fuzzy_predicted_alpha_min",
                        lambda folder: predicted_alpha_min(0.1))


@pytest.fixture(scope="session")
def mpc_predicted_alpha_min(shared_root) -> float:
    """``mpc_loop.predicted_alpha_min(0.1)``: the IDOB-MPC bound at the sweep's step.

    A bisection over 15 eigenvalue problems of order 382, about 4.5 s of CPU; computed
    once per test run (:func:`once_per_run`) for every test that checks it.
    """
    from components.analysis import mpc_loop
    return once_per_run(shared_root, "mpc_predicted_alpha_min",
                        lambda folder: mpc_loop.predicted_alpha_min(0.1))


@pytest.fixture(scope="session")
def recommendation(shared_root):
    """``recommendation(outer, equal)``: ``recommend_alpha(outer=outer, equal=equal)``.

    Each table computed once per test run (:func:`once_per_run`); the IDOB-MPC ones take
    about 4.5 s of CPU each (15 spectral radii of the sampled loop).
    """
    from components.analysis.recommend import recommend_alpha

    def get(outer: str, equal: bool):
        name = f"recommend_alpha_{outer}_{'equal' if equal else 'own'}"
        return once_per_run(shared_root, name,
                            lambda folder: recommend_alpha(outer=outer, equal=equal))
    return get


@pytest.fixture
def dask_scheduler():
    """The address of a local Dask cluster (one single-threaded worker process) for a test's
    sweep: its batches (the predictions, then the runs) connect to it (``run_tasks``'s
    ``scheduler``) instead of each starting and stopping a cluster of two workers, about
    3 s of CPU each. Closed after the test: an idle cluster still takes about 0.1 s of CPU
    per second."""
    import logging

    from dask.distributed import LocalCluster
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                           dashboard_address=None,
                           silence_logs=logging.getLogger("distributed").getEffectiveLevel())
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


# -- a plant FMU from another toolchain (tests/foreign_plant/) ---------------------------
def _hand_written_fmu(tmp_path_factory, folder_name: str, identifier: str) -> Path:
    """The FMU of ``tests/<folder_name>/`` (one C file and its modelDescription), built with
    cc for linux64."""
    import shutil
    import subprocess
    import zipfile

    from components.native.build import fmi_headers
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    source = Path(__file__).parent / folder_name
    c_file = next(source.glob("*.c"))
    folder = tmp_path_factory.mktemp(folder_name)
    library = folder / f"{identifier}.so"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-O2", "-fPIC", "-shared",
                    f"-I{fmi_headers()}", "-o", str(library), str(c_file), "-lm"],
                   check=True, capture_output=True)
    fmu = folder / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.write(source / "modelDescription.xml", "modelDescription.xml")
        archive.write(library, f"binaries/linux64/{identifier}.so")
        archive.write(c_file, f"sources/{c_file.name}")
    return fmu


@pytest.fixture(scope="session")
def foreign_fmu(tmp_path_factory):
    """tests/foreign_plant/: a hand-written FMI 2.0 CS plant FMU that shares no code with
    ours (the paper's perturbed plant, its lags in modal form, stepped exactly), built with
    cc; its variables are ``native_helpers.FOREIGN_NAMES``."""
    return _hand_written_fmu(tmp_path_factory, "foreign_plant", "ForeignPlant")


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory):
    """tests/faulty_plant/: a first-order plant FMU that fails on purpose (the faults: the
    environment variable FAULTY_PLANT, read when it is instantiated; variables v1 v2 y1 y2)."""
    return _hand_written_fmu(tmp_path_factory, "faulty_plant", "FaultyPlant")


@pytest.hookimpl(trylast=True)      # after -m deselects: worksteal splits what remains
def pytest_collection_modifyitems(config, items):
    """The longest tests first on both workers (tests/longest_first.py)."""
    from longest_first import longest_first
    items[:] = longest_first(items)
