"""Build the project's four FMI 2.0 co-simulation FMUs into ``fmus/``.

Each FMU is built with pythonfmu from a one-line script that imports its
adapter class. The package ``components/runtime`` (the core blocks and the
FMU adapters, nothing FMPy-side), every ``.py`` file in it, is bundled into
every FMU as a package
named ``idobfuzzy_<hash>_<model>`` after the hash of its sources and the
model: pythonfmu runs every FMU in the host's one interpreter, so module
names must differ between FMUs (a shared package would keep the search path
of whichever FMU imported it first, which a host may already have deleted),
and an FMU never picks up the host's own ``components``. pythonfmu's Linux
binary is then replaced by the project's loader and C bridge (fmi2Error
instead of fmi2Fatal, reload-safe, loads the Python it was built with, see
:mod:`components.fmu.native`), this Python is recorded in
``resources/python.cfg`` (:mod:`components.fmu.python_runtime`), each FMU
gets its ``documentation/index.html``, and ``fmpy.validation.validate_fmu``
must report no problem. The native C FMUs are built beside them, FMI 2.0 into
``native/`` (:mod:`components.native.build`) and FMI 3.0 into ``fmi3/``
(:mod:`components.native.fmi3`).

Usage::

    python build_fmus.py [--dest fmus] [--only Idob ...]
"""

from __future__ import annotations

import hashlib
import importlib
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
RUNTIME = ROOT / "components" / "runtime"

#: model name -> (adapter module in components/runtime/slaves, class name, core module documented)
MODELS = {
    "GrindingCircuit": ("grinding_circuit", "GrindingCircuit", "plant"),
    "Idob": ("idob", "Idob", "idob"),
    "FuzzyPrefilter": ("fuzzy_prefilter", "FuzzyPrefilter", "fuzzy_pi"),
    "Excitation": ("excitation", "Excitation", "signals"),
    "MpcPrefilter": ("mpc_prefilter", "MpcPrefilter", "mpc"),
}
OPTIONS = {
    "needsExecutionTool": True,     # a Python runtime with numpy must be present
    "canHandleVariableCommunicationStepSize": True,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}


def bundle_sources() -> tuple[list[tuple[str, Path]], str]:
    """The files bundled into every FMU and the hash naming the package.

    Returns
    -------
    files : list of (relative path inside the package, source path)
    digest : str
        First 10 hex digits of the SHA-256 of the files' names and bytes.
    """
    files = sorted((path.relative_to(RUNTIME).as_posix(), path)
                   for path in RUNTIME.rglob("*.py") if "__pycache__" not in path.parts)
    sha = hashlib.sha256()
    for relative, path in files:
        sha.update(relative.encode())
        sha.update(path.read_bytes())
    return files, sha.hexdigest()[:10]


def build(dest: Path, only=None, validate: bool = True, verbose: bool = True) -> list[Path]:
    """Build the FMUs into ``dest`` and return their paths.

    Raises
    ------
    RuntimeError
        If compiling the bridge fails or ``validate_fmu`` reports a problem.
    """
    from pythonfmu import FmuBuilder

    from components.fmu.documentation import write_documentation
    from components.fmu.native import compile_bridge, install_bridge

    names = list(MODELS) if not only else list(only)
    unknown = set(names) - set(MODELS)
    if unknown:
        raise ValueError(f"unknown FMUs {sorted(unknown)}; choose from {list(MODELS)}")
    files, digest = bundle_sources()
    python = f"{sys.version_info.major}.{sys.version_info.minor}"
    dest.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(prefix="idobfuzzy_build_") as tmp:
        work = Path(tmp)
        bridge = compile_bridge(work / "bridge.so")
        sys.path.insert(0, str(work))
        try:
            for name in names:
                adapter, class_name, core = MODELS[name]
                package = f"idobfuzzy_{digest}_{adapter}"
                for relative, source in files:
                    target = work / package / relative
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(source, target)
                script = work / f"{adapter}_fmu_{digest}.py"
                script.write_text(
                    f'"""pythonfmu entry point of the {name} FMU."""\n'
                    f"from {package}.slaves.{adapter} import {class_name}  # noqa: F401\n")
                docs = work / f"doc_{name}"
                write_documentation(docs, name, _interface(name),
                                    importlib.import_module(f"components.runtime.{core}"), python)
                out = Path(FmuBuilder.build_FMU(script, dest=work / "out",
                                                project_files=[work / package],
                                                documentation_folder=docs, **OPTIONS))
                install_bridge(out, bridge_library=bridge)
                final = dest / f"{name}.fmu"
                shutil.move(str(out), final)
                sys.modules.pop(script.stem, None)
                for module in [m for m in sys.modules
                               if m == package or m.startswith(package + ".")]:
                    del sys.modules[module]
                if validate:
                    _validate(final)
                built.append(final)
                if verbose:
                    shown = final.relative_to(Path.cwd()) if final.is_relative_to(Path.cwd()) \
                        else final
                    print(f"built {shown} (package {package}, validate_fmu: no problem)")
        finally:
            sys.path.remove(str(work))
    from components.cosim.kernel import load          # the master's C kernel, compiled once
    from components.native.build import build_native  # the C FMUs beside these (DESIGN 12)
    from components.native.fmi3 import build_fmi3      # and their FMI 3.0 editions (DESIGN 14)
    load()
    return built + build_native(dest / "native", names, validate, verbose) \
        + build_fmi3(dest / "fmi3", names, validate, verbose)


def _interface(name: str):
    from components.system import COMPONENTS as interfaces
    return interfaces[name]


def _validate(fmu: Path) -> None:
    # in a fresh interpreter, so that nothing of this build process can hide
    # a problem of the FMU itself
    code = ("import sys\nfrom fmpy.validation import validate_fmu\n"
            "problems = validate_fmu(sys.argv[1])\n"
            "print('\\n'.join(problems))\nsys.exit(1 if problems else 0)\n")
    result = subprocess.run([sys.executable, "-c", code, str(fmu)],
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"validate_fmu found problems in {fmu.name}:\n"
                           f"{result.stdout}{result.stderr}")


def main(argv=None, prog: str = "python build_fmus.py") -> int:
    from components.commands import Parser, quiet
    parser = Parser(prog, __doc__.splitlines()[0], f"{prog} --only Idob --dest /tmp/fmus")
    parser.add_argument("--dest", type=Path, default=ROOT / "fmus",
                        help="output folder (default: fmus/)")
    parser.add_argument("--only", nargs="+", choices=list(MODELS),
                        help="build only these FMUs")
    args = parser.parse_args(argv)
    quiet(args.verbose)
    try:
        build(args.dest, args.only)
    except (RuntimeError, ValueError) as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
