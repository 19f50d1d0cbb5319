"""Native FMI 2.0 bridge for pythonfmu-built FMUs.

pythonfmu's stock binary (``libpythonfmu-export.so``) turns every Python
exception into ``fmi2Fatal`` and releases the slave object afterwards, which
leaves dangling pointers behind and can crash the importing tool.  This module
compiles our own C bridge (``bridge/fmi2_bridge.c``), which keeps the standard
pythonfmu Python API but reports exceptions as ``fmi2Error`` (or the status in
the exception's ``fmi2_status`` attribute), logs them through the FMI logger
and keeps the instance usable, and installs it into an FMU built by
:meth:`pythonfmu.FmuBuilder.build_FMU`.

Typical use::

    from pathlib import Path
    from pythonfmu import FmuBuilder
    from components.fmu.native import install_bridge

    fmu = FmuBuilder.build_FMU("grinding_circuit.py", dest="build")
    install_bridge(Path(fmu))

The bridge is not linked against libpython: a Python host (FMPy, ...) provides
the Python symbols, a non-Python host must ``LD_PRELOAD`` the libpython whose
headers the bridge was compiled with.

The module only uses the standard library; FMPy's FMI headers are located with
:func:`importlib.util.find_spec` without importing FMPy.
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
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile

__all__ = ["BRIDGE_SOURCE", "compile_bridge", "install_bridge"]

#: Path of the C source of the bridge.
BRIDGE_SOURCE = pathlib.Path(__file__).resolve().parent / "bridge" / "fmi2_bridge.c"

_LINUX_BINARY_DIR = "binaries/linux64"
_SLAVECLASS_MEMBER = "resources/slaveclass.txt"

# In-process cache of compiled bridges: build key -> shared library bytes.
_COMPILED: dict[str, bytes] = {}


def _fmi_include_dir() -> pathlib.Path:
    """Locate FMPy's FMI 2.0 headers (``<fmpy>/c-code``) without importing FMPy.

    Returns
    -------
    pathlib.Path
        Directory containing ``fmi2Functions.h``.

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


def _python_include_dirs() -> list[pathlib.Path]:
    """Return the include directories of the running Python (``Python.h``, ``pyconfig.h``).

    Returns
    -------
    list of pathlib.Path
        Distinct include directories, ``include`` first.
    """
    paths = sysconfig.get_paths()
    dirs: list[pathlib.Path] = []
    for key in ("include", "platinclude"):
        value = paths.get(key)
        if value and pathlib.Path(value) not in dirs:
            dirs.append(pathlib.Path(value))
    return dirs


def _compile_command(source: pathlib.Path, output: pathlib.Path) -> list[str]:
    """Build the compiler command line.

    Parameters
    ----------
    source : pathlib.Path
        C source file.
    output : pathlib.Path
        Shared library to produce.

    Returns
    -------
    list of str
        The command, starting with the compiler (``$CC`` or ``cc``).
    """
    compiler = shlex.split(os.environ.get("CC", "cc"))
    includes: list[str] = []
    for directory in [*_python_include_dirs(), _fmi_include_dir()]:
        includes += ["-I", str(directory)]
    return [
        *compiler,
        "-shared",
        "-fPIC",
        "-O2",
        "-fvisibility=hidden",  # only the FMI2_Export fmi2* functions are exported
        "-DNDEBUG",
        "-pthread",
        *includes,
        str(source),
        "-o",
        str(output),
    ]


def compile_bridge(output: pathlib.Path) -> pathlib.Path:
    """Compile the C bridge into a shared library.

    The library is built with ``cc -shared -fPIC -O2`` against the headers of
    the running Python and FMPy's FMI 2.0 headers.  It is *not* linked against
    libpython.  The result is written atomically (compiled next to `output`,
    then renamed), so a library that is currently loaded by a process is
    never overwritten in place.

    Parameters
    ----------
    output : pathlib.Path
        Path of the shared library to create, e.g.
        ``build/binaries/linux64/GrindingCircuit.so``.  Parent directories
        are created as needed; an existing file is replaced.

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
    output = pathlib.Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{output.name}.", suffix=".tmp", dir=output.parent)
    os.close(fd)
    tmp = pathlib.Path(tmp_name)
    try:
        command = _compile_command(BRIDGE_SOURCE, tmp)
        try:
            result = subprocess.run(command, capture_output=True, text=True, check=False)
        except OSError as exc:
            raise RuntimeError(f"cannot run the C compiler {command[0]!r}: {exc}") from exc
        if result.returncode != 0:
            raise RuntimeError(
                "compiling the FMI bridge failed "
                f"(exit code {result.returncode}):\n{shlex.join(command)}\n{result.stderr}"
            )
        os.chmod(tmp, 0o755)
        os.replace(tmp, output)
    finally:
        if tmp.exists():
            tmp.unlink()
    return output


def _bridge_bytes() -> bytes:
    """Compile the bridge once per process and source version.

    Returns
    -------
    bytes
        Content of the compiled shared library.
    """
    digest = hashlib.sha256(BRIDGE_SOURCE.read_bytes())
    digest.update(repr(_compile_command(BRIDGE_SOURCE, pathlib.Path("out"))).encode())
    key = digest.hexdigest()
    if key not in _COMPILED:
        with tempfile.TemporaryDirectory(prefix="fmi2_bridge_") as tmpdir:
            library = compile_bridge(pathlib.Path(tmpdir) / "bridge.so")
            _COMPILED[key] = library.read_bytes()
    return _COMPILED[key]


def _model_identifier(model_description: bytes) -> str:
    """Read ``<CoSimulation modelIdentifier=...>`` from a modelDescription.xml.

    Parameters
    ----------
    model_description : bytes
        Content of ``modelDescription.xml``.

    Returns
    -------
    str
        The co-simulation model identifier.

    Raises
    ------
    ValueError
        If the FMU has no co-simulation model identifier.
    """
    root = ET.fromstring(model_description)
    node = root.find("CoSimulation")
    identifier = node.get("modelIdentifier") if node is not None else None
    if not identifier:
        raise ValueError("modelDescription.xml has no <CoSimulation modelIdentifier=...>")
    return identifier


def install_bridge(
    fmu_path: pathlib.Path,
    class_name: str | None = None,
    bridge_library: pathlib.Path | None = None,
) -> None:
    """Replace pythonfmu's Linux binary in an FMU by the C bridge.

    The FMU zip is rewritten in place: ``binaries/linux64/<modelIdentifier>.so``
    becomes the compiled bridge and ``resources/slaveclass.txt`` is written with
    the slave class name.  Every other member (``modelDescription.xml``, the
    resources, ``resources/slavemodule.txt``, the win64 dll, ...) is copied
    unchanged, with its original metadata and compression.

    Parameters
    ----------
    fmu_path : pathlib.Path
        FMU produced by ``pythonfmu.FmuBuilder.build_FMU``.
    class_name : str, optional
        Name of the ``Fmi2Slave`` subclass in the slave module.  Defaults to
        the model identifier, which is the class name for pythonfmu-built
        FMUs (unless the class overrides ``modelName``; if the named class is
        missing, the bridge falls back to the module's only ``Fmi2Slave``
        subclass).
    bridge_library : pathlib.Path, optional
        Already compiled bridge (see :func:`compile_bridge`).  By default the
        bridge is compiled once per process and cached.

    Raises
    ------
    FileNotFoundError
        If `fmu_path` does not exist.
    ValueError
        If the FMU has no modelDescription.xml or no co-simulation model
        identifier.
    RuntimeError
        If compiling the bridge fails.
    """
    fmu_path = pathlib.Path(fmu_path)
    if not fmu_path.is_file():
        raise FileNotFoundError(fmu_path)
    library = (
        pathlib.Path(bridge_library).read_bytes() if bridge_library is not None else _bridge_bytes()
    )

    with zipfile.ZipFile(fmu_path) as source:
        try:
            identifier = _model_identifier(source.read("modelDescription.xml"))
        except KeyError as exc:
            raise ValueError(f"{fmu_path} has no modelDescription.xml") from exc
        binary_member = f"{_LINUX_BINARY_DIR}/{identifier}.so"
        slave_class = (class_name or identifier).encode("utf-8")

        fd, tmp_name = tempfile.mkstemp(prefix=f".{fmu_path.name}.", suffix=".tmp", dir=fmu_path.parent)
        os.close(fd)
        tmp = pathlib.Path(tmp_name)
        try:
            with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as target:
                replaced_binary = wrote_class = False
                for info in source.infolist():
                    if info.filename == binary_member:
                        target.writestr(copy.copy(info), library, compress_type=zipfile.ZIP_DEFLATED)
                        replaced_binary = True
                    elif info.filename == _SLAVECLASS_MEMBER:
                        target.writestr(copy.copy(info), slave_class)
                        wrote_class = True
                    else:
                        target.writestr(copy.copy(info), source.read(info))
                if not replaced_binary:
                    new = zipfile.ZipInfo(binary_member)
                    new.external_attr = 0o755 << 16
                    target.writestr(new, library, compress_type=zipfile.ZIP_DEFLATED)
                if not wrote_class:
                    target.writestr(_SLAVECLASS_MEMBER, slave_class)
            shutil.copymode(fmu_path, tmp)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    os.replace(tmp, fmu_path)
