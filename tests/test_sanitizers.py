"""The native FMUs under AddressSanitizer, UBSan and LeakSanitizer, and gcc -fanalyzer (issue 21).

Each native FMU is built again from its own ``sources/`` (the files its
modelDescription lists) with ``-fsanitize=address,undefined
-fno-sanitize-recover=undefined -O1`` when a test first needs it, and kept in
``build/sanitized/`` by a hash of its inputs (every file of the FMU, the compiler
and the flags; an object whose preprocessed source another FMU compiled already is
reused), as is the C test host: the pytest workers and later runs share them; then

- the C test host (``tests/c_host/native_host.c``, sanitized too) runs its
  reload mode (an instance across a ``dlclose``/``dlopen``), its state mode
  (an FMU state set back after a reload and deserialized into a second
  instance, then three more states freed with their instance) and its handles
  mode (a freed FMU state followed by a new one, another instance's state, a
  freed instance whose memory the host reuses); the state mode also frees
  instances holding FMU states after fmi2Terminate and after fmi2Reset (the
  layer before issue 21 leaked them all): no sanitizer report, no leak,
  the numbers of the unsanitized binary, every stale handle refused.  Not
  covered, because it is the registry's documented limit (fmi2_layer.c,
  "handles"): a handle freed *before* the binary was reloaded is checked by
  reading its seal, which AddressSanitizer would report;
- the call fuzzer (``tests/fmi_fuzz.py``) runs 500 sequences per FMU
  (``--fuzz-sequences``) in workers that have the sanitizer runtime preloaded
  (``LD_PRELOAD`` of gcc's libasan, ``PYTHONMALLOC=malloc`` so that
  LeakSanitizer sees Python's references); its children exit through the C
  library so that LeakSanitizer checks each of them, with the leaks of the
  Python interpreter itself suppressed by their allocators' names (none of
  them is ever a frame of FMU code); a report fails the run;
- ``gcc -fanalyzer`` on each model's staged sources reports nothing.

Everything here is marked slow (CI runs it); the fuzz workers run one FMU at a
time, one a core of the pytest worker. The long campaign, on the FMUs of
``fmus/native/``::

    python tests/test_sanitizers.py --model Idob --sequences 5000 [--seed 1] [--jobs 2]
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from native_helpers import NATIVE, ROOT, check_host_modes, fmi_include, host_rows

pytestmark = pytest.mark.slow

SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=undefined",
            "-fno-omit-frame-pointer", "-O1", "-g"]
#: what makes a sanitized process fail at once, and LeakSanitizer cheaper (a short
#: allocation stack, a small quarantine)
ASAN_OPTIONS = "detect_leaks=1:halt_on_error=1:malloc_context_size=8:quarantine_size_mb=32"
UBSAN_OPTIONS = "halt_on_error=1:print_stacktrace=1"
#: allocators of the Python interpreter whose blocks LeakSanitizer cannot see referenced
#: in a forked child (Python ints hold addresses as 30-bit digits, fork reinitialises
#: locks); FMU code calls none of them, so no FMU leak is hidden by these
PYTHON_LEAKS = ["PyThread_allocate_lock", "PyFloat_FromDouble", "PyUnicode_New",
                "_PyObject_New", "gc_alloc"]
REPORT = re.compile(r"ERROR: (AddressSanitizer|LeakSanitizer)|runtime error:")
STEPS, H = 24, 0.37
#: model -> values set in initialization mode (name: value), Real outputs printed
CASES = {
    "GrindingCircuit": ({"u1": 0.3, "u2": -0.2, "g11_delay": 1.3}, ["y1", "y2"]),
    "Idob": ({"u0": 0.4, "y": 0.1, "sample_time": 0.5, "delay": 2.0}, ["u", "d_hat"]),
    "FuzzyPrefilter": ({"r": 1.0, "y": 0.2, "sample_time": 0.5}, ["u0"]),
    "Excitation": ({"r1_step_amplitude": 1.0, "r1_step_time": 3.0, "n1_noise_std": 0.01},
                   ["r1", "n1"]),
    "MpcPrefilter": ({"r1": 0.5, "y2": 0.1, "sample_time": 1.0, "u_min": -0.2, "du_max": 0.05},
                     ["u01", "u02"]),
}


def _cc() -> list[str]:
    return os.environ.get("CC", "cc").split()


#: the sanitized builds, kept by a hash of their inputs (never committed): every pytest
#: worker and every later run with the same inputs reuses them (see :func:`_cached`)
BUILD = ROOT / "build" / "sanitized"


def _runtime() -> Path:
    """gcc's AddressSanitizer runtime (skips if there is none)."""
    path = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True,
                          text=True).stdout.strip()
    if not path or not Path(path).is_file():
        pytest.skip("gcc's AddressSanitizer runtime (libasan.so) is not installed")
    return Path(path)


#: what the fuzz workers' environment adds (:func:`fuzz_environment`): never the compiler's
RUNTIME = ("LD_PRELOAD", "PYTHONMALLOC", "ASAN_OPTIONS", "UBSAN_OPTIONS", "LSAN_OPTIONS",
           "IDOBFUZZY_SANITIZED")


def _tool(command: list[str], cwd: Path, **options) -> subprocess.CompletedProcess:
    """``command`` run in ``cwd`` without the sanitizer runtime's variables."""
    env = {k: v for k, v in os.environ.items() if k not in RUNTIME}
    return subprocess.run(command, cwd=cwd, capture_output=True, env=env, **options)


def _compile(command: list[str], cwd: Path) -> None:
    result = _tool(command, cwd, text=True)
    assert result.returncode == 0 and not result.stderr, result.stderr


@cache
def _toolchain(compiler: tuple[str, ...]) -> bytes:
    """What identifies a compiler: its command, the file it runs and its version."""
    version = _tool([*compiler, "--version"], ROOT).stdout
    found = shutil.which(compiler[0])
    return b"\0".join([" ".join(compiler).encode(), str(Path(found).resolve() if found else "")
                       .encode(), version])


def _digest(*parts: bytes) -> str:
    sha = hashlib.sha256()
    for part in parts:
        sha.update(len(part).to_bytes(8, "little") + part)
    return sha.hexdigest()[:20]


@contextlib.contextmanager
def _locked(path: Path):
    """An exclusive file lock on ``path`` (the other pytest workers wait on it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def _cached(kind: str, key: str, make, keep: int = 3) -> Path:
    """``BUILD/<kind>-<key>``, made by ``make(folder)`` if it is not there yet.

    The folder is made under a lock (a second pytest worker waits and reuses it),
    beside its final name and renamed when complete; of a kind, the ``keep``
    folders used last are kept, the older ones removed.
    """
    final = BUILD / f"{kind}-{key}"
    with _locked(BUILD / f"{kind}.lock"):
        if not final.is_dir():
            part = BUILD / f".{final.name}.{os.getpid()}"
            shutil.rmtree(part, ignore_errors=True)
            try:
                make(part)
            except BaseException:
                shutil.rmtree(part, ignore_errors=True)
                raise
            part.rename(final)
        os.utime(final)                              # used now: kept
        others = sorted((p for p in BUILD.glob(f"{kind}-*") if p.is_dir() and p != final),
                        key=lambda p: p.stat().st_mtime)
        for old in others[:max(0, len(others) - (keep - 1))]:
            shutil.rmtree(old, ignore_errors=True)
    return final


def _tree(folder: Path) -> list[bytes]:
    """Every file of ``folder``: its relative path and its bytes."""
    return [p.relative_to(folder).as_posix().encode() + b"\0" + p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()]


def _object(sources: Path, source: str) -> Path:
    """``source`` of the folder ``sources`` compiled with the sanitizers: one object per
    preprocessed text (the helpers the FMUs share, support.c, lti.c, ..., compile once)."""
    flags = [*_cc(), "-std=c99", "-Wall", "-Wextra", "-Werror", *SANITIZE, "-fPIC", "-I."]
    pre = _tool([*flags, "-E", "-fno-working-directory", source], sources)  # no folder in it
    assert pre.returncode == 0, pre.stderr.decode(errors="replace")
    text = pre.stdout
    key = _digest(_toolchain(tuple(_cc())), " ".join(flags[len(_cc()):]).encode(),
                  source.encode(), text)
    stem = Path(source).stem
    obj = BUILD / "objects" / f"{stem}-{key}.o"
    with _locked(BUILD / "objects" / f"{stem}.lock"):
        if not obj.is_file():
            part = obj.with_name(f".{obj.name}.{os.getpid()}")
            # the debug information names the file as in the FMU (sources/...), not the
            # folder it was compiled in first
            _compile([*flags, f"-fdebug-prefix-map={sources}=sources", "-c", source, "-o",
                      str(part)], sources)
            part.replace(obj)
            for old in sorted(obj.parent.glob(f"{stem}-*.o"), key=lambda p: p.stat().st_mtime,
                              reverse=True)[16:]:
                old.unlink(missing_ok=True)
        os.utime(obj)
    return obj


def sanitized_copy(unzipdir: Path, folder: Path) -> Path:
    """A copy of the extracted native FMU ``unzipdir`` in ``folder``, its linux64 binary
    built with the sanitizers from its own ``sources/`` (those its modelDescription lists;
    an object file whose preprocessed source another FMU already compiled is reused)."""
    from xml.etree import ElementTree as ET
    folder = Path(shutil.copytree(unzipdir, folder))
    md = ET.parse(folder / "modelDescription.xml").getroot()
    sources = [f.get("name") for f in md.iter("File")]
    name = md.find("CoSimulation").get("modelIdentifier")
    binary = folder / "binaries" / "linux64" / f"{name}.so"
    objects = [str(_object(folder / "sources", source)) for source in sources]
    _compile([*_cc(), *SANITIZE, "-shared", "-fPIC", *objects, "-o", str(binary), "-lm"],
             folder / "sources")
    return folder


def sanitized_build(unzipdir: Path) -> Path:
    """:func:`sanitized_copy` of ``unzipdir`` in ``build/sanitized/``, made once per set of
    inputs (every file of the FMU, the compiler, the flags) and reused after."""
    from xml.etree import ElementTree as ET
    md = ET.parse(unzipdir / "modelDescription.xml").getroot()
    name = md.find("CoSimulation").get("modelIdentifier")
    key = _digest(_toolchain(tuple(_cc())), " ".join(SANITIZE).encode(), *_tree(unzipdir))
    return _cached(f"fmu-{name}", key, lambda part: sanitized_copy(unzipdir, part))


def fuzz_environment(folder: Path) -> dict[str, str]:
    """What a fuzz worker needs for a sanitized FMU (the suppressions file goes in folder)."""
    suppressions = folder / "python_leaks.supp"
    suppressions.write_text("".join(f"leak:{f}\n" for f in PYTHON_LEAKS))
    return {"LD_PRELOAD": str(_runtime()), "PYTHONMALLOC": "malloc",
            "ASAN_OPTIONS": ASAN_OPTIONS, "UBSAN_OPTIONS": UBSAN_OPTIONS,
            "LSAN_OPTIONS": f"suppressions={suppressions}:print_suppressions=0",
            "IDOBFUZZY_SANITIZED": "1"}


class _Builds(dict):
    """model -> its sanitized FMU, built (or found in build/sanitized/) when first asked for:
    a pytest worker builds only the FMUs of the tests it runs."""

    def __init__(self, native):
        super().__init__()
        self.native = native

    def __missing__(self, name):
        self[name] = sanitized_build(self.native[name][1])
        return self[name]


@pytest.fixture(scope="module")
def sanitized(native):
    """model -> extracted FMU whose linux64 binary is built sanitized from its sources/."""
    _runtime()
    return _Builds(native)


@pytest.fixture(scope="module")
def hosts():
    """(plain, sanitized) builds of tests/c_host/native_host.c (kept in build/sanitized/)."""
    source = ROOT / "tests" / "c_host" / "native_host.c"
    base = [*_cc(), "-std=c99", "-D_DEFAULT_SOURCE", "-Wall", "-Wextra", "-Werror", "-I",
            str(fmi_include()), str(source)]
    variants = {"plain": ["-O1"], "sanitized": SANITIZE}

    def make(folder):
        folder.mkdir(parents=True)
        for name, flags in variants.items():
            _compile([*base, *flags, "-o", str(folder / name), "-ldl"], folder)

    key = _digest(_toolchain(tuple(_cc())), repr(variants).encode(),
                  *_tree(source.parent), *_tree(fmi_include()))
    folder = _cached("hosts", key, make)
    return folder / "plain", folder / "sanitized"


def _run_host(host: Path, unzipdir: Path, name: str, mode: str):
    md = read_model_description(str(unzipdir / "modelDescription.xml"))
    var = {v.name: v for v in md.modelVariables}
    settings, outputs = CASES[name]
    args = [str(unzipdir / "binaries" / "linux64" / f"{name}.so"), md.guid, "-m", mode,
            "-n", str(STEPS), "-H", repr(H), "-o", ",".join(str(var[n].valueReference)
                                                             for n in outputs)]
    for key, value in settings.items():
        args += ["-s", f"{var[key].type[0]}:{var[key].valueReference}={value!r}"]
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "ASAN_OPTIONS": ASAN_OPTIONS,
           "UBSAN_OPTIONS": UBSAN_OPTIONS}
    return subprocess.run([str(host), *args], capture_output=True, text=True, timeout=120,
                          env=env)


@pytest.mark.parametrize("name", NATIVE)
def test_c_host_reload_state_and_stale_handles_sanitized(sanitized, native, hosts, name):
    plain, sanitized_host = hosts
    expected = _run_host(plain, native[name][1], name, "reload")
    assert expected.returncode == 0, expected.stdout + expected.stderr
    rows = host_rows(expected.stdout, "A")
    assert len(rows) == STEPS and np.ptp(rows[:, 2:]) > 0.0
    for mode in ("reload", "state", "handles"):
        proc = _run_host(sanitized_host, sanitized[name], name, mode)
        assert not REPORT.search(proc.stderr), proc.stderr[-4000:]
        assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
        check_host_modes(mode, proc.stdout, rows)


@pytest.mark.parametrize("name", NATIVE)
def test_fuzzer_on_the_sanitized_fmus_with_leak_checks(sanitized, request, monkeypatch,
                                                       tmp_path, name):
    from fmi_fuzz import fair_jobs, fuzz, report
    folder = sanitized[name]                # built (if it must be) before the variables
    for key, value in fuzz_environment(tmp_path).items():
        monkeypatch.setenv(key, value)      # for the fuzz workers only (read at their exec)
    sequences = request.config.getoption("--fuzz-sequences")
    out = fuzz(name, folder, seed=3, sequences=sequences, jobs=fair_jobs(2),
               timeout=120.0, shrink=10.0)
    print(report(out))
    assert out["sequences"] == sequences
    assert out["failures"] == 0, "\n" + report(out)
    assert out["parsed"] > 0


#: the analyzer's command (and, with -E, the text it analyses)
ANALYZE = ["gcc", "-std=c99", "-fanalyzer", "-I."]


def test_the_analyzer_finds_nothing(tmp_path):
    """``gcc -fanalyzer`` on every model's staged sources (those that do not include the
    model's generated header once), as many at once as this pytest worker has cores. A
    file whose preprocessed text this gcc found nothing in before is not analysed again
    (``build/sanitized/analyzed/``: a mark per clean text, its key the compiler, the flags
    and the text)."""
    from components.native.build import COMMON_C, MODELS, stage_sources
    from fmi_fuzz import fair_jobs
    alike = {"support.c", "lti.c", "element.c", "eq1.c", "qp.c"}   # no model_interface.h
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    seen, jobs = set(), []
    for name in MODELS:
        folder = tmp_path / name
        c_files, _ = stage_sources(name, folder)
        for c in c_files:
            key = c if c in alike else f"{name}/{c}"
            if key not in seen:
                seen.add(key)
                jobs.append((key, folder, c))
    marks = BUILD / "analyzed"

    def analyze(job):
        key, folder, c = job
        pre = subprocess.run([*ANALYZE, "-E", "-fno-working-directory", c], cwd=folder,
                             capture_output=True)
        clean = marks / _digest(_toolchain(("gcc",)), " ".join(ANALYZE).encode(), c.encode(),
                                pre.stdout)
        if pre.returncode == 0 and clean.is_file():
            clean.touch()
            return key, ""
        proc = subprocess.run([*ANALYZE, "-c", c, "-o", os.devnull], cwd=folder,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if proc.returncode == 0 and not proc.stdout:
            marks.mkdir(parents=True, exist_ok=True)
            clean.touch()
        return key, proc.stdout or (f"exit status {proc.returncode}" if proc.returncode else "")

    with ThreadPoolExecutor(fair_jobs()) as pool:
        found = dict(pool.map(analyze, jobs))
    assert set(found) == {c if c in alike else f"{name}/{c}" for name, (own, _) in MODELS.items()
                          for c in (*COMMON_C, *own)}
    assert all(not text for text in found.values()), found


def main(argv=None) -> int:
    """The sanitized fuzz campaign of one native FMU of ``fmus/native/`` (see the docstring)."""
    import argparse
    import sys
    import tempfile

    from fmpy import extract
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from fmi_fuzz import fuzz, report
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--model", choices=NATIVE, required=True)
    parser.add_argument("--fmus", type=Path, default=ROOT / "fmus" / "native")
    parser.add_argument("--sequences", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="sanitized_") as tmp:
        unzipdir = Path(extract(str(args.fmus / f"{args.model}.fmu"), unzipdir=f"{tmp}/fmu"))
        folder = sanitized_copy(unzipdir, Path(tmp) / args.model)
        os.environ.update(fuzz_environment(Path(tmp)))
        out = fuzz(args.model, folder, args.seed, args.sequences, args.jobs, 120.0, 30.0)
    print(report(out))
    return 1 if out["failures"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
