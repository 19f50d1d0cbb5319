"""The native FMUs' win64 and darwin64 binaries: what they export and import, and win64 under wine.

The DLL is read with ``pefile``; the universal Mach-O file with a small parser of
its fat header, load commands and symbol table (below). The macOS binaries are
built and inspected, not run. The win64 binary runs under ``wine64`` in a Windows
build of ``tests/c_host/native_host.c``; its outputs equal the same host's on
Linux within 1e-12.
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description

from native_helpers import EXPORTS, NATIVE, compile_host, host_rows

#: DLLs a native FMU may import: the Windows kernel and the C runtime
ALLOWED_DLL_PREFIXES = ("kernel32.dll", "msvcrt.dll", "ucrtbase.dll", "api-ms-win-crt-")
LC_SYMTAB, LC_LOAD_DYLIB, LC_ID_DYLIB, LC_CODE_SIGNATURE = 0x2, 0xC, 0xD, 0x1D
LC_LOAD_WEAK_DYLIB, LC_REEXPORT_DYLIB = 0x80000018, 0x8000001F
LC_DYLD_INFO, LC_DYLD_INFO_ONLY, LC_DYLD_EXPORTS_TRIE = 0x22, 0x80000022, 0x80000033
CPU = {0x01000007: "x86_64", 0x0100000C: "arm64"}
LINKER_SYMBOLS = {"__mh_dylib_header", "___dso_handle"}


@pytest.mark.parametrize("name", NATIVE)
def test_win64_dll_exports_fmi2_and_imports_only_the_c_runtime(native, name):
    pefile = pytest.importorskip("pefile")
    pe = pefile.PE(str(native[name][1] / "binaries" / "win64" / f"{name}.dll"))
    assert pe.FILE_HEADER.Machine == 0x8664 and pe.is_dll()
    exported = {s.name.decode() for s in pe.DIRECTORY_ENTRY_EXPORT.symbols if s.name}
    assert exported == EXPORTS, exported ^ EXPORTS
    imported = {entry.dll.decode().lower() for entry in pe.DIRECTORY_ENTRY_IMPORT}
    assert imported and all(d.startswith(ALLOWED_DLL_PREFIXES) for d in imported), imported


def macho_slices(data: bytes) -> list[tuple[str, bytes]]:
    """(architecture, thin Mach-O) of a universal file (or of a thin one)."""
    magic, count = struct.unpack_from(">II", data)
    if magic != 0xCAFEBABE:
        return [(CPU[struct.unpack_from("<I", data, 4)[0]], data)]
    slices = []
    for k in range(count):
        cputype, _, offset, size, align = struct.unpack_from(">IIIII", data, 8 + 20 * k)
        assert offset % (1 << align) == 0
        slices.append((CPU[cputype], data[offset:offset + size]))
    return slices


def _uleb(data: bytes, at: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[at]
        value |= (byte & 0x7F) << shift
        at, shift = at + 1, shift + 7
        if byte < 0x80:
            return value, at


def export_trie(data: bytes, start: int, size: int) -> set[str]:
    """The names in a dyld export trie: what ``dlsym`` finds in the image."""
    names, stack = set(), [(0, "")]
    while stack:
        node, prefix = stack.pop()
        terminal, at = _uleb(data, start + node)
        if terminal:
            names.add(prefix)
        at += terminal
        children, at = data[at], at + 1
        for _ in range(children):
            end = data.index(b"\0", at)
            edge = data[at:end].decode()
            child, at = _uleb(data, end + 1)
            assert child < size
            stack.append((child, prefix + edge))
    return names


def macho_info(data: bytes) -> dict:
    """Load commands, dylibs, exports (the trie) and undefined symbols of a thin Mach-O file."""
    magic, cputype, _, filetype, ncmds, _, _, _ = struct.unpack_from("<IIIIIIII", data)
    assert magic == 0xFEEDFACF, hex(magic)
    info = {"filetype": filetype, "commands": [], "dylibs": [], "exported": set(),
            "trie": None, "undefined": set(), "ordinals": set()}
    offset = 32
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, offset)
        info["commands"].append(cmd)
        if cmd in (LC_LOAD_DYLIB, LC_LOAD_WEAK_DYLIB, LC_REEXPORT_DYLIB):
            name_at = struct.unpack_from("<I", data, offset + 8)[0]
            info["dylibs"].append(data[offset + name_at:offset + size].split(b"\0")[0].decode())
        if cmd in (LC_DYLD_INFO, LC_DYLD_INFO_ONLY):
            export_off, export_size = struct.unpack_from("<II", data, offset + 40)
            info["trie"] = export_trie(data, export_off, export_size)
        if cmd == LC_DYLD_EXPORTS_TRIE:
            info["trie"] = export_trie(data, *struct.unpack_from("<II", data, offset + 8))
        if cmd == LC_SYMTAB:
            symoff, nsyms, stroff, _ = struct.unpack_from("<IIII", data, offset + 8)
            for k in range(nsyms):
                strx, ntype, _, desc, _ = struct.unpack_from("<IBBHQ", data, symoff + 16 * k)
                name = data[stroff + strx:].split(b"\0")[0].decode()
                if ntype & 0xE0:             # a debugging (stab) entry
                    continue
                if ntype & 0x01 and ntype & 0x0E == 0x0E:        # N_EXT, N_SECT
                    info["exported"].add(name)
                elif ntype & 0x01 and ntype & 0x0E == 0:          # N_EXT, N_UNDF
                    info["undefined"].add(name)
                    info["ordinals"].add(desc >> 8)               # its library (two-level)
        offset += size
    return info


@pytest.mark.parametrize("name", NATIVE)
def test_darwin64_is_universal_exports_fmi2_and_needs_only_libsystem(native, name):
    data = (native[name][1] / "binaries" / "darwin64" / f"{name}.dylib").read_bytes()
    slices = macho_slices(data)
    assert [arch for arch, _ in slices] == ["x86_64", "arm64"]
    for arch, thin in slices:
        info = macho_info(thin)
        assert info["filetype"] == 6                                 # MH_DYLIB
        # dlsym finds what the export trie holds: the FMI functions (C names start with _)
        # and the two symbols every dylib has (its header, the DSO handle)
        assert info["trie"] == {"_" + f for f in EXPORTS} | LINKER_SYMBOLS, arch
        assert info["exported"] == info["trie"]
        assert info["dylibs"] == ["/usr/lib/libSystem.B.dylib"], info["dylibs"]
        assert info["undefined"] and info["ordinals"] == {1}         # all from libSystem
        assert LC_ID_DYLIB in info["commands"]
        if arch == "arm64":     # arm64 macOS loads only signed code: zig signs ad hoc
            assert LC_CODE_SIGNATURE in info["commands"]


# -- win64 under wine ---------------------------------------------------------------------
#: model -> (values set before fmi2ExitInitializationMode, Real outputs printed)
WINE_CASES = {
    "GrindingCircuit": ({"u1": 0.3, "u2": -0.2, "d_in1": 0.05, "d_out2": 0.01, "n1": 0.001,
                         "g12_delay": 1.23}, ["y1", "y2", "y1_meas", "y2_meas"]),
    "Idob": ({"u0": 0.4, "y": 0.1, "sample_time": 0.5, "delay": 8.47, "order": 2},
             ["u", "d_hat"]),
    "FuzzyPrefilter": ({"r": 1.0, "y": 0.2, "sample_time": 0.6, "output_span": 2},
                       ["u0"]),
    "Excitation": ({"r1_step_amplitude": 1.0, "r1_step_time": 3.0,
                    "d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.2,
                    "n1_noise_std": 0.01, "n2_noise_std": 1.0, "n2_noise_period": 0.37},
                   ["r1", "d_in1", "n1", "n2"]),
    "MpcPrefilter": ({"r1": 0.5, "r2": -0.2, "y2": 0.1, "sample_time": 1.1, "u_max": 0.3,
                      "du_max": 0.05, "g12_delay": 4.63}, ["u01", "u02"]),
}
STEPS, H = 300, 0.37


def _wine() -> str | None:
    return shutil.which("wine64") or shutil.which("wine")


def host_arguments(fmu, settings, outputs) -> list[str]:
    md = read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    args = [md.guid, "-m", "reload", "-n", str(STEPS), "-H", repr(H)]
    for name, value in settings.items():
        args += ["-s", f"{var[name].type[0]}:{var[name].valueReference}={value!r}"]
    return args + ["-o", ",".join(str(var[n].valueReference) for n in outputs)]


@pytest.mark.slow
def test_win64_binary_under_wine_equals_linux(native, tmp_path):
    wine = _wine()
    if wine is None:
        pytest.skip("wine64 is not installed (.ci/run installs it: apt-get install -y wine64)")
    linux_host = compile_host(tmp_path / "native_host")
    windows_host = compile_host(tmp_path / "native_host.exe", windows=True)
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": os.environ.get("HOME", "/root"),
           "WINEDEBUG": "-all"}
    report = []
    for name, (settings, outputs) in WINE_CASES.items():
        fmu, unzipdir = native[name]
        args = host_arguments(fmu, settings, outputs)
        linux = subprocess.run([str(linux_host), str(unzipdir / "binaries" / "linux64" /
                                                     f"{name}.so"), *args],
                               env={"PATH": env["PATH"]}, capture_output=True, text=True,
                               timeout=60)
        assert linux.returncode == 0 and "unloaded: yes" in linux.stdout, linux.stdout
        windows = subprocess.run([wine, str(windows_host), f"binaries\\win64\\{name}.dll", *args],
                                 cwd=unzipdir, env=env, capture_output=True, text=True,
                                 timeout=300)
        assert windows.returncode == 0 and "done" in windows.stdout, \
            windows.stdout[-2000:] + windows.stderr[-2000:]
        assert "unloaded: yes" in windows.stdout
        for instance in ("A", "B"):
            a, b = host_rows(linux.stdout, instance), host_rows(windows.stdout, instance)
            assert a.shape == b.shape == (STEPS, 2 + len(outputs))
            error = float(np.max(np.abs(a - b)))
            assert error <= 1e-12, (name, instance, error)
        same = np.mean(a == b)
        report.append(f"{name}: max |win64 - linux64| = {error:.3g}, equal bits {same:.1%}")
        assert np.ptp(a[:, 2:]) > 0.0
    print("\n".join(report))
