"""Compilers of the native FMUs' binaries, with a cache, and the universal macOS binary.

One C source set, four targets (for FMI 2.0 platform folders; the FMI 3.0 editions take
the same compilers per platform tuple, :data:`FMI3_TARGETS`, with one thin Mach-O file
for each macOS architecture):

- ``linux64``: the system's ``cc`` (or ``$CC``), links only libc and libm;
- ``win64``: ``zig cc -target x86_64-windows-gnu`` (the ``ziglang`` wheel), imports
  only KERNEL32 and the Universal C runtime (``api-ms-win-crt-*``): the objects are
  linked with ``-nostdlib`` against the UCRT import libraries and ``win_crt.c`` (the
  entry point, the printf family over UCRT's ``__stdio_common_*``, the stack probe),
  not against mingw's static runtime, which zig would spend two minutes building on a
  new machine (a binary now takes two seconds from a cold cache);
- ``darwin64``: ``zig cc -target x86_64-macos`` and ``-target aarch64-macos`` (linked
  against libSystem alone, which carries the compiler's runtime functions), joined
  here into one universal (fat) Mach-O file, as the Reference FMUs ship it: FMI 2.0
  has only the one platform folder ``darwin64`` for both architectures, and
  ``dlopen`` picks the slice of the running machine (zig has no ``lipo``).

Each binary is cached under ``build/native-cache/`` by a SHA-256 of the target,
the compiler command and version and every source file's name and bytes, so a
second build (the test fixture, the main job) costs nothing. Each C file is
compiled to an object of its own, cached under ``build/native-cache/objects/`` by
the compile command, the compiler's version and the bytes of the file and of
every header it includes (``#include "..."``, followed through the headers). The
core (``fmi_core.c``), the layers, ``lti.c``, ``element.c``, ``support.c`` and ``qp.c``
include nothing of a model (its variables and GUID are data in ``model_table.c``), so
they compile once per target for all the FMUs, one thread compiling while the others
wait for its object; an FMU's FMI 3.0 edition compiles only ``model_table.c`` (the GUID)
and its layer beyond its FMI 2.0 one.
Standard library only.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import shlex
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

__all__ = ["TARGETS", "FMI3_TARGETS", "CACHE", "STRICT_FLAGS", "WIN_CRT", "compile_target",
           "fat_macho", "zig", "windows_steps"]

ROOT = Path(__file__).resolve().parents[2]
#: where compiled binaries are kept, by hash (``build/`` is not committed)
CACHE = ROOT / "build" / "native-cache"
#: the flags every source file must pass without a warning
STRICT_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror"]

#: platform folder -> (file suffix, zig targets or None for the system cc)
TARGETS = {
    "linux64": (".so", None),
    "win64": (".dll", ("x86_64-windows-gnu",)),
    "darwin64": (".dylib", ("x86_64-macos", "aarch64-macos")),
}

#: what a win64 binary links instead of mingw's static runtime (not an FMU source)
WIN_CRT = Path(__file__).resolve().with_name("win_crt.c")
_UCRT = ["runtime", "math", "stdio", "heap", "convert", "string", "utility", "private"]
WINDOWS_LIBRARIES = [f"-lapi-ms-win-crt-{part}-l1-1-0" for part in _UCRT] + ["-lkernel32"]

#: FMI 3.0 platform tuple -> (file suffix, zig targets or None for the system cc)
FMI3_TARGETS = {
    "x86_64-linux": (".so", None),
    "x86_64-windows": (".dll", ("x86_64-windows-gnu",)),
    "x86_64-darwin": (".dylib", ("x86_64-macos",)),
    "aarch64-darwin": (".dylib", ("aarch64-macos",)),
}

_CPU = {"x86_64-macos": (0x01000007, 3, 12), "aarch64-macos": (0x0100000C, 0, 14)}


def zig() -> list[str]:
    """The command that runs ``zig`` from the ``ziglang`` wheel."""
    return [sys.executable, "-m", "ziglang"]


@functools.lru_cache(maxsize=None)
def _version(command: tuple[str, ...]) -> str:
    """First line of the compiler's version (part of the cache key)."""
    args = list(command) + (["version"] if command[-1] == "ziglang" else ["--version"])
    try:
        out = subprocess.run(args, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        raise RuntimeError(f"cannot run the C compiler {shlex.join(args)}: {error}") from None
    return out.splitlines()[0] if out else ""


def windows_steps(sources: list[str], flags: list[str], link: list[str],
                  executable: bool = False) -> list[list[str]]:
    """The commands that build a win64 binary from ``sources`` (and :data:`WIN_CRT`).

    Each C file (``win_crt.c`` must lie beside them) is compiled with ``flags``;
    the objects are linked with ``link`` (e.g. ``-shared``) and ``-nostdlib``
    against :data:`WINDOWS_LIBRARIES`. The last command still needs ``-o``.
    """
    compile_ = [*zig(), "cc", "-target", "x86_64-windows-gnu", *flags]
    crt = ["-DWIN_CRT_EXE"] if executable else []
    entry = ["-Wl,--entry,mainCRTStartup", "-Wl,--subsystem,console"] if executable else []
    objects = [f"{Path(c).stem}.obj" for c in sources] + ["win_crt.obj"]
    steps = [[*compile_, "-c", c, "-o", o] for c, o in zip(sources, objects)]
    steps.append([*compile_, *crt, "-c", WIN_CRT.name, "-o", objects[-1]])
    return steps + [[*zig(), "cc", "-target", "x86_64-windows-gnu", *link, *entry, "-nostdlib",
                     *objects, *WINDOWS_LIBRARIES]]


def _macos_steps(zig_target: str, identifier: str, sources: list[str]) -> list[list[str]]:
    """Objects, then a link against libSystem alone (``-nostdlib -lSystem``).

    libSystem carries the compiler's runtime functions on macOS, so zig need not
    build its own compiler-rt for the target (8 s a target on a new machine).
    """
    compile_ = [*zig(), "cc", "-target", zig_target, *STRICT_FLAGS, "-O2", "-I.",
                "-fvisibility=hidden"]
    objects = [f"{Path(c).stem}.o" for c in sources]
    return [[*compile_, "-c", c, "-o", o] for c, o in zip(sources, objects)] + [
        [*zig(), "cc", "-target", zig_target, "-shared", "-nostdlib", *objects, "-lSystem",
         f"-Wl,-install_name,@rpath/{identifier}.dylib"]]


def _steps(zig_target: str | None, identifier: str, sources: list[str]) -> list[list[str]]:
    """The compiler commands for one architecture, run in the folder of ``sources``."""
    if zig_target and zig_target.endswith("windows-gnu"):
        return windows_steps(sources, [*STRICT_FLAGS, "-O2", "-I."], ["-shared"])
    if zig_target:
        return _macos_steps(zig_target, identifier, sources)
    cc = shlex.split(os.environ.get("CC", "cc"))
    objects = [f"{Path(c).stem}.o" for c in sources]
    return [[*cc, *STRICT_FLAGS, "-O2", "-I.", "-fPIC", "-fvisibility=hidden", "-c", c, "-o", o]
            for c, o in zip(sources, objects)] + [
        [*cc, "-shared", *objects, "-Wl,-z,defs", "-lm"]]


#: object file name -> the lock its compile holds: the build's threads compile the same
#: model-independent file (``fmi_core.c``, ``lti.c`` ...) for many FMUs at once, and one of
#: them compiles it while the others wait and copy it
_IN_FLIGHT: dict[str, threading.Lock] = {}
_IN_FLIGHT_LOCK = threading.Lock()

_INCLUDE = re.compile(rb'^[ \t]*#[ \t]*include[ \t]*"([^"]+)"', re.MULTILINE)


def _included(folder: Path, name: str, seen: set[str]) -> set[str]:
    """``name`` and every file of ``folder`` it includes with quotes, followed through."""
    path = folder / name
    if name not in seen and path.is_file():
        seen.add(name)
        for header in _INCLUDE.findall(path.read_bytes()):
            _included(folder, header.decode(), seen)
    return seen


def _cached_object(step: list[str], folder: Path, objects: Path, version: str,
                   env: dict) -> None:
    """Run the compile command ``step`` (``-c source -o object``) in ``folder``, or copy
    its object from ``objects`` (keyed by the command, ``version`` and the bytes of the
    source and of every header it includes)."""
    source, target = step[step.index("-c") + 1], step[step.index("-o") + 1]
    key = hashlib.sha256(repr((step, version)).encode())
    for name in sorted(_included(folder, source, set())):
        key.update(name.encode() + b"\0" + (folder / name).read_bytes() + b"\0")
    cached = objects / f"{Path(target).stem}-{key.hexdigest()[:24]}{Path(target).suffix}"
    with _IN_FLIGHT_LOCK:          # one compile per object: the build's threads wait for it
        lock = _IN_FLIGHT.setdefault(cached.name, threading.Lock())
    with lock:
        if not cached.is_file():
            _run(step, folder, env, target)
            _store(cached, (folder / target).read_bytes())
            return
    shutil.copyfile(cached, folder / target)


def _store(cached: Path, data: bytes) -> None:
    """Write ``data`` to the cache file ``cached`` atomically (a part file, then a rename),
    so a concurrent build reads a whole file or none."""
    cached.parent.mkdir(parents=True, exist_ok=True)
    part = cached.with_name(f"{cached.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    part.write_bytes(data)
    os.replace(part, cached)


def _run(command: list[str], folder: Path, env: dict, what: str) -> None:
    result = subprocess.run(command, cwd=folder, capture_output=True, text=True, env=env)
    if result.returncode != 0 or result.stderr.strip():
        raise RuntimeError(f"compiling {what} failed (exit code {result.returncode}):\n"
                           f"{shlex.join(command)}\n{result.stderr[-4000:]}")


def run_steps(steps: list[list[str]], folder: Path, output: Path,
              objects: Path | None = None, version: str = "") -> bytes:
    """Run ``steps`` in ``folder``, the last with ``-o output``; the binary's bytes.

    With ``objects``, each compile command (``-c``) takes its object from that cache
    folder when the command, the compiler ``version`` and the bytes of the source and
    its headers are the same.

    Raises
    ------
    RuntimeError
        If a command fails or writes anything to stderr (a warning).
    """
    env = dict(os.environ, ZIG_GLOBAL_CACHE_DIR=os.environ.get(
        "ZIG_GLOBAL_CACHE_DIR", str(Path.home() / ".cache" / "zig")))
    if any(WIN_CRT.name in step for step in steps):
        shutil.copy2(WIN_CRT, folder / WIN_CRT.name)
    for step in steps[:-1]:
        if objects is not None and "-c" in step and "-o" in step:
            _cached_object(step, folder, objects, version, env)
        else:
            _run(step, folder, env, output.name)
    _run(steps[-1] + ["-o", str(output)], folder, env, output.name)
    return output.read_bytes()


def compile_target(platform: str, identifier: str, folder: Path, sources: list[str],
                   cache: Path | None = CACHE) -> bytes:
    """The binary of one platform folder, compiled from ``folder`` (or from the cache).

    Parameters
    ----------
    platform : str
        A key of :data:`TARGETS` or of :data:`FMI3_TARGETS`.
    identifier : str
        The modelIdentifier (file name of the binary).
    folder : Path
        The FMU's ``sources/`` folder: every file the compiler reads is in it.
    sources : list of str
        The C files to compile (file names in ``folder``).
    cache : Path or None
        Cache folder; None compiles every time.

    Returns
    -------
    bytes
        The shared library (for ``darwin64`` the universal binary).

    Raises
    ------
    RuntimeError
        If a compiler is missing, fails or warns.
    """
    suffix, zig_targets = {**TARGETS, **FMI3_TARGETS}[platform]
    commands = [_steps(t, identifier, sources) for t in (zig_targets or (None,))]
    compiler = tuple(zig()) if zig_targets else tuple(commands[0][0][:1])
    version = _version(compiler)
    key = hashlib.sha256(repr((platform, commands, version)).encode())
    for path in sorted(folder.iterdir()) + [WIN_CRT]:
        key.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    cached = cache / f"{identifier}-{platform}-{key.hexdigest()[:24]}{suffix}" if cache else None
    if cached is not None and cached.is_file():
        return cached.read_bytes()
    with tempfile.TemporaryDirectory(prefix="native_build_") as tmp:
        work = Path(tmp) / "sources"
        shutil.copytree(folder, work)
        objects = cache / "objects" if cache is not None else None
        slices = [(t, run_steps(c, work, Path(tmp) / f"{identifier}-{t or platform}{suffix}",
                                objects, version))
                  for t, c in zip(zig_targets or (None,), commands)]
    data = slices[0][1] if len(slices) == 1 else fat_macho(slices)
    if cached is not None:
        _store(cached, data)
    return data


def fat_macho(slices: list[tuple[str, bytes]]) -> bytes:
    """A universal Mach-O file of thin ones (``lipo -create``).

    Parameters
    ----------
    slices : list of (zig target, thin Mach-O bytes)
        ``x86_64-macos`` and/or ``aarch64-macos``.

    Returns
    -------
    bytes
        ``FAT_MAGIC`` header, one ``fat_arch`` per slice, each slice at an offset
        aligned to its page size (2**12 for x86_64, 2**14 for arm64).
    """
    header = struct.pack(">II", 0xCAFEBABE, len(slices))
    offset = 8 + 20 * len(slices)
    arches, body = b"", b""
    for target, data in slices:
        cputype, subtype, align = _CPU[target]
        start = -(-(offset + len(body)) // (1 << align)) * (1 << align)
        body += b"\0" * (start - offset - len(body)) + data
        arches += struct.pack(">IIIII", cputype, subtype, start, len(data), align)
    return header + arches + body
