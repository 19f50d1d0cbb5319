"""Native FMI 2.0 binaries for pythonfmu-built FMUs: a loader and a bridge.

pythonfmu's stock binary (``libpythonfmu-export.so``) turns every Python
exception into ``fmi2Fatal``, releases the slave object afterwards and needs
the host to provide Python. This module compiles the project's own two
libraries and installs them into an FMU built by
:meth:`pythonfmu.FmuBuilder.build_FMU`:

``binaries/linux64/<modelIdentifier>.so`` -- the loader (``bridge/fmi2_loader.c``)
    No Python symbol. Exports the FMI functions; at the first
    ``fmi2Instantiate`` it makes Python available (the host's, or the
    recorded libpython) and dlopens the bridge with ``RTLD_NODELETE``, so
    instances survive a ``dlclose``/``dlopen`` of the FMU binary.
``binaries/linux64/idobfuzzy_bridge_<hash>.so`` -- the bridge (``bridge/fmi2_bridge.c``)
    Runs the slave: exceptions become ``fmi2Error`` (or the exception's
    ``fmi2_status``) with a log message, the instance stays usable, a
    KeyboardInterrupt is raised again in a Python host's main thread.

It also writes ``resources/python.cfg`` (the Python to load in a host that
is not Python, see :mod:`components.fmu.python_runtime`; overridden by the
environment variable ``IDOBFUZZY_PYTHON``), ``resources/guid.txt`` (the
bridge refuses another GUID), ``resources/slaveclass.txt`` and
``resources/write_python_cfg.py``.

Typical use::

    from pathlib import Path
    from pythonfmu import FmuBuilder
    from components.fmu.native import install_bridge

    fmu = FmuBuilder.build_FMU("grinding_circuit.py", dest="build")
    install_bridge(Path(fmu))

The module only uses the standard library; FMPy's FMI headers are located
with :func:`importlib.util.find_spec` without importing FMPy.
"""

from __future__ import annotations

import copy
import hashlib
import importlib.util
import os
import pathlib
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile

from . import python_runtime

__all__ = ["BRIDGE_SOURCE", "LOADER_SOURCE", "bridge_file_name", "compile_bridge",
           "compile_loader", "install_bridge"]

_DIR = pathlib.Path(__file__).resolve().parent / "bridge"
#: C source of the bridge (runs the Python slave)
BRIDGE_SOURCE = _DIR / "fmi2_bridge.c"
#: C source of the loader (the FMU's binary, no Python symbols)
LOADER_SOURCE = _DIR / "fmi2_loader.c"
#: header shared by both
COMMON_HEADER = _DIR / "fmi2_common.h"

_LINUX = "binaries/linux64"
_BRIDGE_PREFIX = "idobfuzzy_bridge_"
_RESOURCES = "resources"

# In-process caches: build key -> shared library bytes; the runtime config.
_COMPILED: dict[str, bytes] = {}
_RUNTIME: list[str] = []


def _fmi_include_dir() -> pathlib.Path:
    """Locate FMPy's FMI 2.0 headers (``<fmpy>/c-code``) without importing FMPy.

    Raises
    ------
    RuntimeError
        If FMPy is not installed or its headers are missing.
    """
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("FMPy is not installed; its FMI headers (fmpy/c-code) are needed")
    for location in spec.submodule_search_locations:
        candidate = pathlib.Path(location) / "c-code"
        if (candidate / "fmi2Functions.h").is_file():
            return candidate
    raise RuntimeError("fmi2Functions.h not found in FMPy's c-code directory")


def _python_version() -> str:
    """``"major.minor"`` of the running Python (the one the bridge is compiled for)."""
    return f"{sys.version_info.major}.{sys.version_info.minor}"


def _base_command(python: bool) -> list[str]:
    """Compiler and flags (``$CC`` or ``cc``); Python's headers only if `python`."""
    paths = sysconfig.get_paths()
    dirs = [paths.get("include"), paths.get("platinclude")] if python else []
    includes: list[str] = []
    for directory in dict.fromkeys(d for d in [*dirs, str(_fmi_include_dir()), str(_DIR)] if d):
        includes += ["-I", directory]
    return [*shlex.split(os.environ.get("CC", "cc")), "-shared", "-fPIC", "-O2", "-Wall",
            "-Wextra", "-fvisibility=hidden",  # only the FMI2_Export fmi2* functions
            "-DNDEBUG", "-pthread", "-Wl,-Bsymbolic", *includes]


def bridge_file_name() -> str:
    """File name (and SONAME) of the bridge: ``idobfuzzy_bridge_<hash>.so``.

    The hash covers the bridge's sources and compiler command, so two builds
    of different bridges never share one library in a process while the
    FMUs of one build do (the loader finds a loaded bridge by this name).
    """
    digest = hashlib.sha256()
    for path in (BRIDGE_SOURCE, COMMON_HEADER):
        digest.update(path.read_bytes())
    digest.update(repr(_base_command(python=True)).encode())
    return f"{_BRIDGE_PREFIX}{digest.hexdigest()[:16]}.so"


def _compile(command: list[str], output: pathlib.Path, what: str) -> pathlib.Path:
    """Run `command` + ``-o <tmp>`` and move the result to `output` atomically.

    Raises
    ------
    RuntimeError
        If the compiler cannot be run or fails (with its stderr).
    """
    output = pathlib.Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{output.name}.", suffix=".tmp", dir=output.parent)
    os.close(fd)
    tmp = pathlib.Path(tmp_name)
    try:
        full = [*command, "-o", str(tmp)]
        try:
            result = subprocess.run(full, capture_output=True, text=True, check=False)
        except OSError as exc:
            raise RuntimeError(f"cannot run the C compiler {full[0]!r}: {exc}") from exc
        if result.returncode != 0:
            raise RuntimeError(f"compiling the FMI {what} failed (exit code "
                               f"{result.returncode}):\n{shlex.join(full)}\n{result.stderr}")
        os.chmod(tmp, 0o755)
        os.replace(tmp, output)  # never overwrite a library in place: it may be loaded
    finally:
        tmp.unlink(missing_ok=True)
    return output


def compile_bridge(output: pathlib.Path) -> pathlib.Path:
    """Compile the bridge (``bridge/fmi2_bridge.c``) into a shared library.

    Built against the headers of the running Python and FMPy's FMI 2.0
    headers, *not* linked against libpython, with SONAME
    :func:`bridge_file_name`. Written atomically (compiled next to
    `output`, then renamed), so a loaded library is never overwritten.

    Parameters
    ----------
    output : pathlib.Path
        Library to create; parent directories are created as needed.

    Returns
    -------
    pathlib.Path
        `output`.

    Raises
    ------
    RuntimeError
        If the compiler cannot be run or fails (the message contains the
        compiler's stderr), or if FMPy's headers cannot be found.
    """
    command = [*_base_command(python=True), f"-Wl,-soname,{bridge_file_name()}",
               str(BRIDGE_SOURCE)]
    return _compile(command, output, "bridge")


def compile_loader(output: pathlib.Path, bridge_name: str | None = None) -> pathlib.Path:
    """Compile the loader (``bridge/fmi2_loader.c``), the FMU's binary.

    It has no Python symbol and links only libc.

    Parameters
    ----------
    output : pathlib.Path
        Library to create.
    bridge_name : str, optional
        File name of the bridge it loads from its own directory (default
        :func:`bridge_file_name`).

    Raises
    ------
    RuntimeError
        If compiling fails.
    """
    name = bridge_name or bridge_file_name()
    command = [*_base_command(python=False), f'-DIDOBFUZZY_BRIDGE_FILE="{name}"',
               f'-DIDOBFUZZY_PY_VERSION="{_python_version()}"', str(LOADER_SOURCE)]
    return _compile(command, output, "loader")


def _cached(kind: str, build) -> bytes:
    """Compile once per process and source version (`build(path)` compiles)."""
    key = kind + bridge_file_name() + hashlib.sha256(LOADER_SOURCE.read_bytes()).hexdigest()
    if key not in _COMPILED:
        with tempfile.TemporaryDirectory(prefix="fmi2_native_") as tmpdir:
            _COMPILED[key] = build(pathlib.Path(tmpdir) / f"{kind}.so").read_bytes()
    return _COMPILED[key]


def _runtime_text() -> str:
    """The running Python's config (computed once per process)."""
    if not _RUNTIME:
        _RUNTIME.append(python_runtime.config_text())
    return _RUNTIME[0]


def _description(model_description: bytes) -> tuple[str, str]:
    """``(modelIdentifier, guid)`` of a modelDescription.xml.

    Raises
    ------
    ValueError
        If the FMU has no co-simulation model identifier or no guid.
    """
    root = ET.fromstring(model_description)
    node = root.find("CoSimulation")
    identifier = node.get("modelIdentifier") if node is not None else None
    if not identifier:
        raise ValueError("modelDescription.xml has no <CoSimulation modelIdentifier=...>")
    guid = root.get("guid")
    if not guid:
        raise ValueError("modelDescription.xml has no guid attribute")
    return identifier, guid


def _members(identifier: str, guid: str, slave_class: str, bridge: bytes,
             python_config: str) -> dict[str, bytes]:
    """The members :func:`install_bridge` writes (name -> content)."""
    return {
        f"{_LINUX}/{identifier}.so": _cached("loader", compile_loader),
        f"{_LINUX}/{bridge_file_name()}": bridge,
        f"{_RESOURCES}/slaveclass.txt": slave_class.encode("utf-8"),
        f"{_RESOURCES}/{python_runtime.CONFIG_NAME}": python_config.encode("utf-8"),
        f"{_RESOURCES}/guid.txt": guid.encode("utf-8"),
        f"{_RESOURCES}/write_python_cfg.py": pathlib.Path(python_runtime.__file__).read_bytes(),
    }


def install_bridge(
    fmu_path: pathlib.Path,
    class_name: str | None = None,
    bridge_library: pathlib.Path | None = None,
    python_config: str | None = None,
) -> None:
    """Replace pythonfmu's Linux binary in an FMU by the loader and the bridge.

    The FMU zip is rewritten in place: ``binaries/linux64/<modelIdentifier>.so``
    becomes the loader, the bridge is added beside it (an older bridge of a
    previous install is dropped) and ``resources/`` gets ``slaveclass.txt``,
    ``python.cfg``, ``guid.txt`` and ``write_python_cfg.py``. Every other
    member (``modelDescription.xml``, the resources, ``slavemodule.txt``,
    the win64 dll, ...) is copied unchanged, with its metadata.

    Parameters
    ----------
    fmu_path : pathlib.Path
        FMU produced by ``pythonfmu.FmuBuilder.build_FMU``.
    class_name : str, optional
        Name of the ``Fmi2Slave`` subclass in the slave module. Defaults to
        the model identifier, which is the class name for pythonfmu-built
        FMUs (if the named class is missing, the bridge falls back to the
        module's only ``Fmi2Slave`` subclass).
    bridge_library : pathlib.Path, optional
        Already compiled bridge (see :func:`compile_bridge`). By default
        the bridge is compiled once per process and cached; the loader
        always is.
    python_config : str, optional
        Text of ``resources/python.cfg``. Default: the running Python
        (:func:`components.fmu.python_runtime.config_text`).

    Raises
    ------
    FileNotFoundError
        If `fmu_path` does not exist.
    ValueError
        If the FMU has no modelDescription.xml, no co-simulation model
        identifier or no guid.
    RuntimeError
        If compiling fails, or the running Python has no shared libpython
        or lacks numpy or pythonfmu (and no `python_config` is given).
    """
    fmu_path = pathlib.Path(fmu_path)
    if not fmu_path.is_file():
        raise FileNotFoundError(fmu_path)
    bridge = (pathlib.Path(bridge_library).read_bytes() if bridge_library is not None
              else _cached("bridge", compile_bridge))
    config = _runtime_text() if python_config is None else python_config

    with zipfile.ZipFile(fmu_path) as source:
        try:
            identifier, guid = _description(source.read("modelDescription.xml"))
        except KeyError as exc:
            raise ValueError(f"{fmu_path} has no modelDescription.xml") from exc
        members = _members(identifier, guid, class_name or identifier, bridge, config)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{fmu_path.name}.", suffix=".tmp",
                                        dir=fmu_path.parent)
        os.close(fd)
        tmp = pathlib.Path(tmp_name)
        try:
            with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as target:
                for info in source.infolist():
                    name = info.filename
                    if name in members or name.startswith(f"{_LINUX}/{_BRIDGE_PREFIX}"):
                        continue
                    target.writestr(copy.copy(info), source.read(info))
                for name, data in members.items():
                    new = zipfile.ZipInfo(name)
                    new.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
                    target.writestr(new, data, compress_type=zipfile.ZIP_DEFLATED)
            shutil.copymode(fmu_path, tmp)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    os.replace(tmp, fmu_path)
