"""Build the native FMI 2.0 co-simulation FMUs into ``fmus/native/`` (DESIGN section 12).

Each FMU holds

- ``modelDescription.xml`` and ``sources/model_interface.h``, both generated
  from the block's interface table (:mod:`components.native.generate`);
- ``sources/``: the FMI 2.0 entry points (``fmi2_layer.c``) over the core they share
  with the FMI 3.0 editions (``fmi_core.c``, :mod:`components.native.fmi3`; the model's
  variables and GUID as its data in ``model_table.c``), the
  helpers (``support.c``), the block's model code (and ``lti.c`` where it needs the
  delayed LTI primitive), their headers and the FMI 2.0 headers (from FMPy's
  ``c-code``), so that ``cc -std=c99 -Wall -Wextra -Werror`` builds the FMU from
  its own files alone; the C files are listed in ``<SourceFiles>``;
- ``binaries/linux64/<id>.so``, ``binaries/win64/<id>.dll`` and
  ``binaries/darwin64/<id>.dylib`` (universal x86_64 + arm64), all from those
  sources (:mod:`components.native.toolchain`).

The loop FMUs ``IdobFuzzyLoop.fmu`` and ``IdobMpcLoop.fmu`` (:mod:`components.loops`:
the blocks of a closed loop compiled into one binary, stepped by ``loop.c``) are built
beside them, whenever one of their blocks is. ``fmpy.validation.validate_fmu`` must
report no problem. Usage::

    python -m components.native.build [--dest fmus/native] [--only Idob ...]
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import os
import sys
import threading
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .generate import guid_for, guid_header, interface_header, model_description, work_header
from .toolchain import CACHE, TARGETS, compile_target

__all__ = ["MODELS", "TRIVIAL", "C_WORK", "WRAPPER", "SOURCES", "fmi_headers",
           "stage_sources", "checked", "build_native", "build_trivial", "build_c_work"]

#: folder of the C sources
SOURCES = Path(__file__).resolve().parent
#: the C files every FMI 2.0 FMU shares (an FMI 3.0 edition has fmi3_layer.c for fmi2_layer.c)
COMMON_C = ("fmi2_layer.c", "fmi_core.c", "model_table.c", "support.c")
COMMON_H = ("fmi_core.h", "model.h", "support.h")
#: model name -> its own C files (beside the common ones) and extra headers
MODELS = {
    "Excitation": (("excitation.c",), ()),
    "GrindingCircuit": (("element.c", "lti.c", "eq1.c", "plant.c"),
                        ("element.h", "lti.h", "eq1.h")),
    "FuzzyPrefilter": (("fuzzy.c",), ()),
    "Idob": (("lti.c", "eq1.c", "idob.c"), ("lti.h", "eq1.h")),
    "MpcPrefilter": (("element.c", "lti.c", "eq1.c", "qp.c", "mpc.c"),
                     ("element.h", "lti.h", "eq1.h", "qp.h")),
}
#: the FMI-call floor of the benchmark: every model's interface with the trivial model
TRIVIAL = {name: (("trivial.c",), ()) for name in MODELS}
#: the benchmark's measure of the C work: the loop FMUs' blocks, stepped by loop.c without
#: the per-step saves that make a loop's step all or nothing (:func:`build_c_work`)
C_WORK = {name: None for name in ("IdobFuzzyLoop", "IdobMpcLoop")}
#: the wrapper of a plant FMU from elsewhere (built for that FMU when used:
#: :func:`components.native.wrapper.wrapped_plant_fmu`)
WRAPPER = {"WrappedPlant": (("wrapper.c",), ())}
#: FMI version -> (its entry points beside the core, its headers from FMPy's c-code)
LAYERS = {
    2: ("fmi2_layer.c", ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")),
    3: ("fmi3_layer.c", ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")),
}
FMI_HEADERS = LAYERS[2][1] + LAYERS[3][1]


def fmi_headers() -> Path:
    """FMPy's folder of the FMI 2.0 and 3.0 headers (``<fmpy>/c-code``), found without importing FMPy.

    Raises
    ------
    RuntimeError
        If FMPy or its headers are missing.
    """
    spec = importlib.util.find_spec("fmpy")
    for location in (spec.submodule_search_locations or []) if spec else []:
        folder = Path(location) / "c-code"
        if all((folder / name).is_file() for name in FMI_HEADERS):
            return folder
    raise RuntimeError("FMPy's FMI headers (fmpy/c-code/fmi2Functions.h, fmi3Functions.h) "
                       "are needed")


def _interface(name: str):
    from components.loops import LOOPS, loop_interface
    from components.runtime import ports
    from components.system import COMPONENTS
    if name in WRAPPER:
        return ports.INTERFACE
    return loop_interface(LOOPS[name]) if name in LOOPS else COMPONENTS[name]


def stage_sources(name: str, folder: Path, models: dict = MODELS,
                  fmi: int = 2, extra: dict | None = None) -> tuple[list[str], str]:
    """Write the ``sources/`` of one FMU into ``folder``.

    ``models`` maps the model name to its own C files and headers
    (:data:`MODELS`, or :data:`TRIVIAL` for the benchmark's floor); a loop of
    :data:`components.loops.LOOPS` gets its blocks' files from :data:`MODELS` and its
    generated ones (:func:`components.native.loop_sources.loop_sources`). ``fmi`` is
    the FMI version of the entry points (:data:`LAYERS`); ``extra`` (file name ->
    bytes) are further generated headers, part of the GUID (the WrappedPlant's).

    Returns
    -------
    c_files : list of str
        The C files to compile, in ``<SourceFiles>`` order.
    guid : str
        The FMU's GUID (a hash of its interface and sources).
    """
    from components.loops import LOOPS
    if name in LOOPS:
        from .loop_sources import loop_sources
        own_c, own_h, generated = loop_sources(LOOPS[name], MODELS, models is not C_WORK)
    else:
        (own_c, own_h), generated = models[name], {}
    layer, headers = LAYERS[fmi]
    c_files = [layer, *COMMON_C[1:], *own_c]
    files = {n: (SOURCES / n).read_bytes() for n in [*c_files, *COMMON_H, *own_h]
             if n not in generated}
    files.update(generated)
    files.update(extra or {})
    files.update({n: (fmi_headers() / n).read_bytes() for n in headers})
    files["work_bounds.h"] = work_header().encode()
    interface = _interface(name)
    guid = guid_for(name, interface, files)
    files["model_interface.h"] = interface_header(name, interface).encode()
    files["model_guid.h"] = guid_header(name, guid).encode()
    folder.mkdir(parents=True, exist_ok=True)
    for file_name, data in files.items():
        (folder / file_name).write_bytes(data)
    return c_files, guid


def _write_fmu(final: Path, members: dict[str, bytes]) -> Path:
    """Zip ``members`` into ``final`` (written beside it, then renamed)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for member, data in members.items():
            info = zipfile.ZipInfo(member, date_time=(2024, 1, 1, 0, 0, 0))
            info.external_attr = (0o755 if member.startswith("binaries/") else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
    # a name of this process and thread: builders of one FMU at once never share it
    part = final.with_name(f".{final.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    part.write_bytes(buffer.getvalue())
    part.replace(final)     # never rewrite an FMU a host may have open
    return final


def build_native(dest: Path, only=None, validate: bool = True, verbose: bool = True,
                 models: dict = MODELS, platforms=TARGETS, cache: Path | None = CACHE) -> list[Path]:
    """Build the native FMUs into ``dest`` and return their paths.

    Parameters
    ----------
    dest : Path
        Output folder (created).
    only : sequence of str, optional
        Model names to build (those without a native version are skipped); all of them
        by default.
    validate : bool
        Run ``fmpy.validation.validate_fmu`` on each FMU.
    verbose : bool
        Print one line per FMU.
    models : dict
        Model name -> own C files and headers (:data:`MODELS`); the loop
        container is built only from these.
    platforms : sequence of str
        Platform folders of :data:`~components.native.toolchain.TARGETS` to build.
    cache : Path or None
        The compiler cache (None compiles every time).

    Raises
    ------
    ValueError
        For a name that is no block of ``components.system.COMPONENTS``.
    RuntimeError
        If a compiler fails or warns, or ``validate_fmu`` reports a problem.
    """
    from components.system import COMPONENTS
    unknown = sorted(set(only or ()) - set(COMPONENTS))
    if unknown:
        raise ValueError(f"unknown FMUs {unknown}; the native ones are {list(MODELS)}")
    names = [name for name in (only or models) if name in models]   # blocks without C: skipped
    if models is MODELS:          # and every loop that holds a block built here (DESIGN 12)
        from components.loops import LOOPS
        names += [loop for loop, spec in LOOPS.items()
                  if set(spec.topology.instances.values()) & set(names)]
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(prefix="native_build_") as tmp, \
            ThreadPoolExecutor(max_workers=8) as pool:
        staged = {}
        for name in names:       # every binary of every FMU compiles at once
            sources = Path(tmp) / name / "sources"
            c_files, guid = stage_sources(name, sources, models)
            staged[name] = (sources, c_files, guid, {
                platform: pool.submit(compile_target, platform, name, sources, c_files, cache)
                for platform in platforms})
        for name, (sources, c_files, guid, futures) in staged.items():
            members = {"modelDescription.xml": model_description(name, _interface(name), guid,
                                                                 c_files)}
            members.update({f"sources/{p.name}": p.read_bytes()
                            for p in sorted(sources.iterdir())})
            members.update({f"binaries/{platform}/{name}{TARGETS[platform][0]}": f.result()
                            for platform, f in futures.items()})
            built.append(_write_fmu(dest / f"{name}.fmu", members))
    return checked(built, validate, verbose, f"native: {', '.join(platforms)}")


def checked(built: list[Path], validate: bool, verbose: bool, what: str) -> list[Path]:
    """``built``, each FMU checked by ``fmpy.validation.validate_fmu`` (if ``validate``;
    ``RuntimeError`` listing the problems) and announced with ``what`` (if ``verbose``)."""
    for fmu in built:
        if validate:
            from fmpy.validation import validate_fmu
            problems = validate_fmu(str(fmu))
            if problems:
                raise RuntimeError(f"validate_fmu found problems in {fmu}:\n" + "\n".join(problems))
        if verbose:
            print(f"built {fmu} ({what}; validate_fmu: no problem)")
    return built


def build_trivial(dest: Path) -> Path:
    """The benchmark's trivial C FMUs (:data:`TRIVIAL`, linux64 only, not cached) into ``dest``.

    Each has the modelDescription and ``model_interface.h`` of the native FMU
    of the same name, generated from the same interface table, and the
    shared FMI layer; its model copies inputs to outputs at each step.
    """
    build_native(dest, validate=False, verbose=False, models=TRIVIAL, platforms=("linux64",),
                 cache=None)
    return Path(dest)


def build_c_work(dest: Path) -> Path:
    """The benchmark's C-work FMUs (:data:`C_WORK`, linux64 only, not cached) into ``dest``:
    each loop FMU built without its per-step saves (``LOOP_ROLLBACK`` 0 in ``loop.c``)."""
    build_native(dest, validate=False, verbose=False, models=C_WORK, platforms=("linux64",),
                 cache=None)
    return Path(dest)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path,
                        default=Path(__file__).resolve().parents[2] / "fmus" / "native")
    parser.add_argument("--only", nargs="+", choices=list(MODELS))
    args = parser.parse_args(argv)
    try:
        build_native(args.dest, args.only)
    except (RuntimeError, ValueError) as error:
        print(f"build_native: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
