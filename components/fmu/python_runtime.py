"""Record the Python runtime that an FMU's binary loads (``resources/python.cfg``).

The FMUs run Python code. Their Linux binary is a small loader without any
Python symbol: in a host that is not a Python program it loads the shared
libpython recorded here (``RTLD_GLOBAL``), then the bridge, which starts
Python with this file's home and module search path. In a Python host
(FMPy, libcosimpy, ecospy) the file is not used: the host's own Python runs
the FMU (it must be CPython of the recorded version with numpy and
pythonfmu).

The format is plain ``key=value`` lines (``#`` starts a comment line):

``version``
    ``major.minor`` of the CPython, e.g. ``3.11``.
``libpython``
    Path of its shared library (``libpython3.11.so.1.0``).
``home``
    Its installation prefix (``sys.base_prefix``), Python's ``home``.
``executable``
    Optional: its interpreter (``sys.executable`` of the embedded Python).
``path``
    One entry of the module search path, repeated, in order: the standard
    library, ``lib-dynload`` and the site-packages directories that hold
    numpy and pythonfmu.

The environment variable :data:`ENV_VAR` (``IDOBFUZZY_PYTHON``), if set,
names a file of this format that is used instead of the recorded one.
Write one for the running Python with::

    python -m components.fmu.python_runtime > python.cfg
    export IDOBFUZZY_PYTHON=$PWD/python.cfg

The module uses only the standard library, so it also runs as a plain
script: every FMU carries a copy as ``resources/write_python_cfg.py``.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
import sysconfig
from pathlib import Path

__all__ = ["CONFIG_NAME", "ENV_VAR", "REQUIRED_PACKAGES", "config_text", "parse_config",
           "runtime_config", "main"]

#: environment variable naming a config file that replaces the recorded one
ENV_VAR = "IDOBFUZZY_PYTHON"
#: name of the recorded config inside the FMU's ``resources/``
CONFIG_NAME = "python.cfg"
#: packages the FMU code imports (besides the standard library)
REQUIRED_PACKAGES = ("numpy", "pythonfmu")
#: keys of a config, in the order they are written; ``path`` repeats
KEYS = ("version", "libpython", "home", "executable", "path")
#: keys a config may omit
OPTIONAL_KEYS = ("executable",)


def _libpython() -> Path:
    """The shared libpython of the running interpreter.

    Raises
    ------
    RuntimeError
        If this Python has no shared libpython (built without
        ``--enable-shared`` and no ``libpython*.so`` beside it).
    """
    get = sysconfig.get_config_var
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    names = [n for n in (get("INSTSONAME"), get("LDLIBRARY"), f"libpython{version}.so.1.0",
                         f"libpython{version}.so") if n and ".so" in n]
    dirs = [Path(d) for d in (get("LIBDIR"), get("LIBPL")) if d]
    if get("MULTIARCH") and get("LIBDIR"):
        dirs.append(Path(get("LIBDIR")) / get("MULTIARCH"))
    for directory in dirs:
        for name in names:
            if (directory / name).is_file():
                return directory / name
    raise RuntimeError(
        f"Python {sys.version.split()[0]} at {sys.base_prefix} has no shared libpython "
        f"(looked for {sorted(set(names))} in {[str(d) for d in dirs]}); the FMU needs a "
        "CPython built with --enable-shared")


def _package_dir(name: str) -> Path:
    """The sys.path entry that holds the top-level package `name`.

    Raises
    ------
    RuntimeError
        If the package is not importable.
    """
    # searched in the installation's part of sys.path only: in a process that runs FMUs,
    # an FMU's resources folder (with its own copy of pythonfmu) may stand before it
    spec = importlib.machinery.PathFinder.find_spec(name, _installation_path())
    if spec is None or not spec.origin or spec.origin in ("built-in", "frozen"):
        raise RuntimeError(f"{name} is not importable in Python {sys.version.split()[0]} "
                           f"({sys.executable}); the FMU needs {' and '.join(REQUIRED_PACKAGES)}")
    origin = Path(spec.origin)
    return origin.parent.parent if origin.name == "__init__.py" else origin.parent


def _prefixes() -> set[Path]:
    return {Path(p).resolve() for p in (sys.prefix, sys.base_prefix, sys.exec_prefix,
                                        sys.base_exec_prefix)}


def _installation_path() -> list[str]:
    """The entries of ``sys.path`` inside this Python's installation (or its venv)."""
    prefixes = _prefixes()
    out = []
    for entry in sys.path:
        if entry and os.path.exists(entry):
            path = Path(entry).resolve()
            if any(path == p or p in path.parents for p in prefixes):
                out.append(entry)
    return out


def _search_path() -> list[str]:
    """The module search path to record: the installation part of ``sys.path``.

    Entries of ``sys.path`` that exist and lie in the installation (under
    ``sys.prefix``, ``sys.base_prefix``, ``sys.exec_prefix``) or hold a
    required package are kept in order; the current directory, a script's
    directory and build folders are not. The directories of the required
    packages are appended if ``sys.path`` did not list them.
    """
    prefixes = _prefixes()
    required = [_package_dir(name).resolve() for name in REQUIRED_PACKAGES]
    kept: list[str] = []
    for entry in sys.path:
        if not entry or not os.path.exists(entry):
            continue
        path = Path(entry).resolve()
        inside = any(path == p or p in path.parents for p in prefixes)
        if (inside or path in required) and str(path) not in kept:
            kept.append(str(path))
    for path in required:
        if str(path) not in kept:
            kept.append(str(path))
    return kept


def runtime_config() -> dict[str, object]:
    """The config of the running Python.

    Returns
    -------
    dict
        ``version``, ``libpython``, ``home``, ``executable`` (str) and
        ``path`` (list of str).

    Raises
    ------
    RuntimeError
        If this Python has no shared libpython or lacks a required package.
    """
    return {"version": f"{sys.version_info.major}.{sys.version_info.minor}",
            "libpython": str(_libpython()), "home": sys.base_prefix,
            "executable": sys.executable, "path": _search_path()}


def config_text(config: dict[str, object] | None = None) -> str:
    """Format a config (default: :func:`runtime_config`) as the file's text.

    Raises
    ------
    ValueError
        If a key is missing or a value contains a line break.
    """
    config = runtime_config() if config is None else config
    lines = ["# Python runtime of this FMU (read by binaries/linux64 in a host that is not",
             f"# Python). Set {ENV_VAR}=<file of this format> to use another Python;",
             "# write one with: python3 resources/write_python_cfg.py > python.cfg"]
    for key in KEYS:
        if key not in config and key in OPTIONAL_KEYS:
            continue
        if key not in config:
            raise ValueError(f"Python runtime config has no {key!r}")
        values = config[key] if key == "path" else [config[key]]
        for value in values:
            if "\n" in str(value) or "\r" in str(value):
                raise ValueError(f"Python runtime config: {key} {value!r} contains a line break")
            lines.append(f"{key}={value}")
    return "\n".join(lines) + "\n"


def parse_config(text: str) -> dict[str, object]:
    """Parse a config's text (the inverse of :func:`config_text`).

    Raises
    ------
    ValueError
        If a line is not ``key=value`` or a key is unknown.
    """
    config: dict[str, object] = {"path": []}
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        key, sep, value = line.partition("=")
        if not sep or key.strip() not in KEYS:
            raise ValueError(f"Python runtime config line {number}: expected one of "
                             f"{'/'.join(KEYS)}=value, got {line!r}")
        if key.strip() == "path":
            config["path"].append(value)
        else:
            config[key.strip()] = value
    return config


def main(argv=None) -> int:
    """Print the config of the running Python (``python -m ... > python.cfg``)."""
    args = sys.argv[1:] if argv is None else list(argv)
    if args:
        print(f"usage: python -m components.fmu.python_runtime > {CONFIG_NAME}\n"
              f"(then export {ENV_VAR}=/path/to/{CONFIG_NAME})", file=sys.stderr)
        return 2
    try:
        sys.stdout.write(config_text())
    except RuntimeError as error:
        print(f"python_runtime: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
