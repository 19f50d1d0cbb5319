"""The FMUs the tests run, built once per set of build inputs and shared by every worker.

``built_fmus()`` hashes everything ``build_fmus.py`` reads -- the script, every
source file under ``components/`` (Python, C, headers), the Python that
records itself in each FMU and the versions of pythonfmu and FMPy -- and
returns ``build/test-fmus/<hash>/``. The first caller builds it in a fresh
interpreter under an exclusive file lock while the others wait; later calls,
later pytest runs and the slow suite after the quick one reuse it. Older
builds are removed. The files are made read-only, so no test can change what
the next one runs.
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib.metadata
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "build" / "test-fmus"
_SUFFIXES = {".py", ".c", ".h"}


def build_key() -> str:
    """First 16 hex digits of the SHA-256 of every build input."""
    sha = hashlib.sha256()
    for name in ("pythonfmu", "fmpy", "ziglang"):
        sha.update(f"{name}={importlib.metadata.version(name)}\n".encode())
    # the interpreter's path as one string however it was called (.ci/run's
    # ``tests/../.venv/bin/python`` is pytest's ``.venv/bin/python``)
    sha.update(f"{os.path.normpath(os.path.abspath(sys.executable))}\n{sys.version}\n".encode())
    files = [ROOT / "build_fmus.py"] + sorted(
        p for p in (ROOT / "components").rglob("*")
        if p.suffix in _SUFFIXES and "__pycache__" not in p.parts)
    for path in files:
        sha.update(path.relative_to(ROOT).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return sha.hexdigest()[:16]


def built_fmus() -> Path:
    """The folder with the current build (made if needed): ``<Model>.fmu`` and ``native/``.

    Raises
    ------
    RuntimeError
        With the build's output if ``build_fmus.py`` fails.
    """
    CACHE.mkdir(parents=True, exist_ok=True)
    folder = CACHE / build_key()
    with open(CACHE / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)          # the others wait for the one that builds
        if not (folder / "complete").is_file():
            part = CACHE / f".{folder.name}.{os.getpid()}"
            shutil.rmtree(part, ignore_errors=True)
            result = subprocess.run([sys.executable, str(ROOT / "build_fmus.py"), "--dest",
                                     str(part)], capture_output=True, text=True, cwd=ROOT)
            if result.returncode != 0:
                shutil.rmtree(part, ignore_errors=True)
                raise RuntimeError(f"build_fmus.py failed:\n{result.stdout}{result.stderr}")
            for path in part.rglob("*"):
                if path.is_file():
                    path.chmod(stat.S_IRUSR | stat.S_IRGRP | stat.S_IROTH)
            (part / "complete").write_text(result.stdout)
            shutil.rmtree(folder, ignore_errors=True)
            part.rename(folder)
            for old in CACHE.iterdir():                   # earlier builds: never used again
                if old.is_dir() and old != folder and not old.name.startswith("."):
                    shutil.rmtree(old, ignore_errors=True)
    return folder
