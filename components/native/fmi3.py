"""Build the FMI 3.0 co-simulation editions of the native FMUs into ``fmus/fmi3/`` (DESIGN 14).

Each FMU is its FMI 2.0 twin of :mod:`components.native.build` with the other
entry points over the same core: the same model C code, the same interface
table, the same state bytes. It holds

- ``modelDescription.xml`` (:func:`~components.native.generate.model_description_fmi3`)
  and ``sources/model_interface.h``, both generated from the block's interface table;
- ``sources/``: ``fmi3_layer.c``, ``fmi_core.c``, ``model_table.c``, ``support.c``, the model files,
  their headers and FMPy's FMI 3.0 headers, with the standard
  ``sources/buildDescription.xml`` that lists the C files
  (:func:`~components.native.generate.build_description`), so that a host compiles
  the FMU from its own files alone;
- ``binaries/x86_64-linux/<id>.so`` (libc and libm only), ``binaries/x86_64-windows/<id>.dll``,
  ``binaries/x86_64-darwin/<id>.dylib`` and ``binaries/aarch64-darwin/<id>.dylib``, all
  from those sources (:data:`~components.native.toolchain.FMI3_TARGETS`).

``fmpy.validation.validate_fmu`` must report no problem. Usage::

    python -m components.native.fmi3 [--dest fmus/fmi3] [--only Idob ...]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .build import MODELS, _interface, _write_fmu, checked, stage_sources
from .generate import build_description, model_description_fmi3
from .toolchain import CACHE, FMI3_TARGETS, compile_target

__all__ = ["build_fmi3", "DEST"]

#: where build_fmus.py puts them
DEST = Path(__file__).resolve().parents[2] / "fmus" / "fmi3"


def build_fmi3(dest: Path = DEST, only=None, validate: bool = True, verbose: bool = True,
               platforms=FMI3_TARGETS, cache: Path | None = CACHE) -> list[Path]:
    """Build the FMI 3.0 FMUs of :data:`~components.native.build.MODELS` into ``dest``.

    Parameters
    ----------
    dest : Path
        Output folder (created).
    only : sequence of str, optional
        Model names (those without a native version are skipped); all by default.
    validate : bool
        Run ``fmpy.validation.validate_fmu`` on each FMU.
    verbose : bool
        Print one line per FMU.
    platforms : sequence of str
        Platform tuples of :data:`~components.native.toolchain.FMI3_TARGETS`.
    cache : Path or None
        The compiler cache (None compiles every time).

    Returns
    -------
    list of Path
        The FMUs written.

    Raises
    ------
    RuntimeError
        If a compiler fails or warns, or ``validate_fmu`` reports a problem.
    """
    names = [name for name in (only or MODELS) if name in MODELS]
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(prefix="fmi3_build_") as tmp, \
            ThreadPoolExecutor(max_workers=8) as pool:
        staged = {}
        for name in names:       # every binary of every FMU compiles at once
            sources = Path(tmp) / name / "sources"
            c_files, token = stage_sources(name, sources, fmi=3)
            (sources / "buildDescription.xml").write_bytes(build_description(name, c_files))
            staged[name] = (sources, token, {
                platform: pool.submit(compile_target, platform, name, sources, c_files, cache)
                for platform in platforms})
        for name, (sources, token, futures) in staged.items():
            members = {"modelDescription.xml": model_description_fmi3(name, _interface(name),
                                                                      token)}
            members.update({f"sources/{p.name}": p.read_bytes()
                            for p in sorted(sources.iterdir())})
            members.update({f"binaries/{platform}/{name}{FMI3_TARGETS[platform][0]}": f.result()
                            for platform, f in futures.items()})
            built.append(_write_fmu(dest / f"{name}.fmu", members))
    return checked(built, validate, verbose, f"FMI 3.0: {', '.join(platforms)}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=DEST)
    parser.add_argument("--only", nargs="+", choices=list(MODELS))
    args = parser.parse_args(argv)
    try:
        build_fmi3(args.dest, args.only)
    except (RuntimeError, ValueError) as error:
        print(f"build_fmi3: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
