"""An FMI cross-check package of the native FMUs (issue 12, deliverable 5; issue 18, item 7b).

Writes, in the layout of the FMI cross-check rules (``fmi-cross-check`` repository), one
tree per FMI version (:data:`TREES`):

- ``fmus/2.0/cs/linux64/IDOB-FUZZY-cosim/<version>/<Model>/`` for every native FMI 2.0 FMU
  (``fmus/native/``: the five blocks and the loop FMUs ``IdobFuzzyLoop`` and
  ``IdobMpcLoop``), and ``fmus/3.0/cs/x86_64-linux/IDOB-FUZZY-cosim/<version>/<Model>/``
  for every FMI 3.0 edition (``fmus/fmi3/``: the five blocks; the loops are FMI 2.0 only),
  each with ``<Model>.fmu`` (a copy of the built FMU), ``<Model>_in.csv`` (for FMUs with
  inputs), ``<Model>_ref.opt``, ``<Model>_ref.csv`` (every output, simulated with FMPy
  from that ``_in.csv`` and ``_ref.opt``) and ``ReadMe.md``;
- the import check: ``results/<fmi>/cs/<platform>/FMPy/<fmpy version>/IDOB-FUZZY-cosim/
  <version>/<Model>/`` with ``<Model>_out.csv`` and, only when that run reproduces
  ``_ref.csv`` (within the rules' band and within 1e-12), an empty ``passed`` file; a
  stale one is removed. Nothing else writes ``passed``.

The reference runs use every parameter's default (the rules set no parameters), so
Excitation gives zeros; the inputs are sampled at every step, so a host that interpolates
linearly sees the same values at the communication points. Every file is written
atomically. A missing FMU is an error that names the file.

Then the package is validated (:func:`validate`), every problem reported: the FMI 2.0
tree by FMPy's repository walk ``fmpy.cross_check.validate_vendor_repo.validate_repo``
(what ``python -m fmpy.cross_check.validate_vendor_repo results/cross-check`` runs), the
FMI 3.0 tree by the two per-folder validators that the walk calls, ``validate_test_fmu``
on every ``fmus/3.0/...`` model folder and ``validate_cross_check_result`` on every
``results/3.0/...`` one. The walk cannot be used for it: FMPy 0.3.32 skips (though it
counts) every folder whose FMI version is not 1.0 or 2.0 or whose platform is not one of
the old names (``c-code darwin64 linux32 linux64 win32 win64``), so the FMI 3.0 tree
would pass unread. The per-folder validators take version and type from the path and
check what they check for FMI 2.0: file sizes, the model description (against the FMI
3.0 schema, ``fmiVersion`` 3.0, co-simulation), ``_ref.opt``, every column of
``_in.csv`` and ``_ref.csv`` a variable of the FMU, and, where ``passed`` is, ``_out.csv``
within the rules' band around ``_ref.csv``.

Run ``python -m scenarios.cross_check [--out results/cross-check] [--fmus fmus/native]
[--fmi3 fmus/fmi3] [--check]`` (``--check``: only re-run the import check on an existing
package, and validate it).
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.cross_check")

import shutil
import sys
import tomllib
import zipfile
from pathlib import Path

import numpy as np

from components.atomic import atomic_path, write_text
from components.commands import Parser, quiet
from components.loops import LOOPS
from components.native.build import MODELS as BLOCKS

from .api import DEFAULT_FMUS, DEFAULT_RESULTS, ROOT

__all__ = ["TOOL", "VERSION", "PLATFORMS", "TREES", "EXPERIMENTS", "model_dirs", "find_fmus",
           "export", "import_check", "validate", "main"]

TOOL = "IDOB-FUZZY-cosim"
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
#: FMI version -> the platform folder of its tree (the rules' names for 2.0, the tuple for 3.0)
PLATFORMS = {"2.0": "linux64", "3.0": "x86_64-linux"}
#: FMI version -> its models: every FMU that build_fmus.py writes into fmus/native (2.0)
#: and into fmus/fmi3 (3.0: the blocks only)
TREES = {"2.0": (*BLOCKS, *LOOPS), "3.0": tuple(BLOCKS)}
#: relative tolerance of the import check beyond the rules' band
TOLERANCE = 1e-12


def _step(t, at, size=1.0):
    return np.where(t >= at, size, 0.0)


def _lag(t, at, size=1.0, tau=10.0):
    """The first-order response ``size (1 - exp(-(t - at)/tau))`` to a step at ``at``."""
    return np.where(t >= at, size * (1.0 - np.exp(-np.maximum(t - at, 0.0) / tau)), 0.0)


def _loop_signals():
    return {"d_in1": lambda t: 0.1 * np.sin(0.01 * t), "d_in2": lambda t: 0.1 * np.sin(0.01 * t),
            "r1": lambda t: _step(t, 100.0, 0.01)}


#: model -> (stop time in s, step size in s, input name -> signal of t); unnamed inputs are 0
EXPERIMENTS = {
    "Excitation": (10.0, 0.1, {}),
    "GrindingCircuit": (150.0, 0.1, {
        "u1": lambda t: _step(t, 5.0), "u2": lambda t: 0.5 * np.sin(0.05 * t),
        "d_in1": lambda t: _step(t, 60.0, 0.1), "d_out2": lambda t: _step(t, 100.0, -0.05),
        "n1": lambda t: 0.001 * np.sin(2.0 * t)}),
    "FuzzyPrefilter": (60.0, 0.1, {
        "r": lambda t: _step(t, 5.0), "y": lambda t: _lag(t, 5.0)}),
    "Idob": (100.0, 0.1, {
        "u0": lambda t: _step(t, 5.0), "y": lambda t: 0.2 * np.sin(0.1 * t)}),
    # set-point steps between the MPC's samples (every 5 s), each output answering its own
    "MpcPrefilter": (100.0, 0.1, {
        "r1": lambda t: _step(t, 2.0), "r2": lambda t: _step(t, 32.0, -0.5),
        "y1": lambda t: _lag(t, 2.0), "y2": lambda t: _lag(t, 32.0, -0.5)}),
    "IdobFuzzyLoop": (200.0, 0.1, _loop_signals()),
    "IdobMpcLoop": (200.0, 0.1, _loop_signals()),
}


def model_dirs(out: Path, section: str = "fmus", fmi: str = "2.0") -> dict[str, Path]:
    """model -> its folder in the ``fmus`` tree or (``section="results"``) the FMPy results
    tree of FMI version ``fmi`` (``"2.0"`` or ``"3.0"``)."""
    import fmpy
    out = Path(out)
    if section == "fmus":
        base = out / "fmus" / fmi / "cs" / PLATFORMS[fmi] / TOOL / VERSION
    else:
        base = (out / "results" / fmi / "cs" / PLATFORMS[fmi] / "FMPy" / fmpy.__version__
                / TOOL / VERSION)
    return {model: base / model for model in TREES[fmi]}


def _csv(array) -> str:
    names = array.dtype.names
    lines = [",".join(names)]
    lines += [",".join(repr(float(row[n])) for n in names) for row in array]
    return "\n".join(lines) + "\n"


def _opt(start, stop, step) -> str:
    return (f"StartTime, {start!r}\nStopTime, {stop!r}\nStepSize, {step!r}\n"
            f"RelTol, 1e-06\n")


def _run(fmu: Path, folder: Path, model: str):
    """Simulate ``fmu`` with FMPy from the folder's ``_in.csv`` and ``_ref.opt``."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv, read_ref_opt_file
    opt = read_ref_opt_file(str(folder / f"{model}_ref.opt"))
    in_csv = folder / f"{model}_in.csv"
    signals = read_csv(str(in_csv)) if in_csv.is_file() else None
    return simulate_fmu(str(fmu), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                        step_size=opt["StepSize"], output_interval=opt["StepSize"],
                        input=signals), opt


def _readme(model, fmu, md, stop, step, inputs) -> str:
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
    platforms = sorted({n.split("/")[1] for n in names if n.startswith("binaries/")
                        and n.count("/") > 1})
    sources = ", sources in `sources/`" if any(n.startswith("sources/") for n in names) else ""
    return (f"# {model}\n\n{md.description or ''}\n\n"
            f"Exported by {TOOL} {VERSION} (native C FMU, FMI {md.fmiVersion} co-simulation, "
            f"no runtime dependency; binaries for {', '.join(platforms)}{sources}).\n\n"
            f"- Experiment: 0 to {stop} s, fixed communication step {step} s, every parameter "
            f"at its default.\n"
            f"- Inputs (`{model}_in.csv`): {', '.join(inputs) or 'none'}, sampled at every step.\n"
            f"- Reference (`{model}_ref.csv`): {', '.join(outputs)}, simulated with FMPy "
            f"(`fmpy.simulate_fmu`, step size = output interval = StepSize of "
            f"`{model}_ref.opt`).\n\n"
            f"Reproduce: `python -m scenarios.cross_check` in the project.\n")


def find_fmus(fmu_dir: Path, fmi: str = "2.0") -> dict[str, Path]:
    """model -> its FMU in ``fmu_dir``, for every model of the ``fmi`` tree.

    Raises
    ------
    FileNotFoundError
        Naming the first missing FMU (and how many more are missing).
    """
    fmus = {model: Path(fmu_dir) / f"{model}.fmu" for model in TREES[fmi]}
    missing = [fmu for fmu in fmus.values() if not fmu.is_file()]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise FileNotFoundError(f"{missing[0]} not found{more}; run python build_fmus.py")
    return fmus


def export(fmu_dir: Path, out: Path, verbose: bool = True, fmi: str = "2.0") -> dict[str, Path]:
    """Write the ``fmus`` tree of FMI version ``fmi`` of the package; return model -> folder.

    Parameters
    ----------
    fmu_dir : Path
        Folder of the FMUs of that version: ``fmus/native`` for ``"2.0"``, ``fmus/fmi3``
        for ``"3.0"``; every model of :data:`TREES` must be there.
    out : Path
        The package's root (``results/cross-check``).
    fmi : str
        ``"2.0"`` or ``"3.0"``.

    Raises
    ------
    FileNotFoundError
        If one of the FMUs is missing (the message names it).
    ValueError
        If an FMU is not of version ``fmi``, or an experiment sets an input it lacks.
    """
    from fmpy import read_model_description
    written = {}
    fmus = find_fmus(fmu_dir, fmi)      # all there before anything is written
    for model, folder in model_dirs(out, fmi=fmi).items():
        fmu = fmus[model]
        stop, step, signals = EXPERIMENTS[model]
        md = read_model_description(str(fmu))
        if md.fmiVersion != fmi:
            raise ValueError(f"{fmu} is an FMI {md.fmiVersion} FMU, not FMI {fmi}")
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        unknown = sorted(set(signals) - set(inputs))
        if unknown:
            raise ValueError(f"{model} has no inputs {unknown}")
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(folder / f"{model}.fmu") as part:
            shutil.copyfile(fmu, part)
        write_text(folder / f"{model}_ref.opt", _opt(0.0, stop, step))
        in_csv = folder / f"{model}_in.csv"
        if inputs:
            t = np.arange(round(stop / step) + 1) * step
            table = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in inputs])
            table["time"] = t
            for name, signal in signals.items():
                table[name] = signal(t)
            write_text(in_csv, _csv(table))
        else:
            in_csv.unlink(missing_ok=True)
        result, _ = _run(fmu, folder, model)
        write_text(folder / f"{model}_ref.csv", _csv(result))
        write_text(folder / "ReadMe.md", _readme(model, fmu, md, stop, step, inputs))
        written[model] = folder
        if verbose:
            print(f"exported {folder} ({len(result)} samples)")
    return written


def _problem(result, reference, opt):
    """What keeps ``result`` from reproducing ``reference``, or None."""
    from fmpy.cross_check import validate_result
    problem = validate_result(result=result, reference=reference,
                              t_start=opt["StartTime"], t_stop=opt["StopTime"])
    if problem is not None:
        return problem
    for name in reference.dtype.names:
        ref = reference[name]
        if len(result) != len(ref) or name not in result.dtype.names:
            return f"{name}: {len(result)} samples, {len(ref)} in the reference"
        error = float(np.max(np.abs(result[name] - ref)))
        if error > TOLERANCE * max(1.0, float(np.max(np.abs(ref)))):
            return f"{name} differs from the reference by {error:.3g}"
    return None


def import_check(out: Path, verbose: bool = True) -> dict[tuple[str, str], bool]:
    """Re-run every exported FMU with FMPy; write ``_out.csv`` and, if it matches, ``passed``.

    Returns
    -------
    dict
        (FMI version, model) -> True if ``_ref.csv`` was reproduced (``passed`` written).

    Raises
    ------
    FileNotFoundError
        If an FMU of :data:`TREES` is not in the package (the message names it).
    """
    from fmpy.util import read_csv
    for fmi in TREES:
        for model, folder in model_dirs(out, fmi=fmi).items():
            if not (folder / f"{model}.fmu").is_file():
                raise FileNotFoundError(f"{folder / f'{model}.fmu'} not found (export the "
                                        f"package first: run without --check)")
    outcome = {}
    for fmi in TREES:
        results = model_dirs(out, "results", fmi)
        for model, folder in model_dirs(out, fmi=fmi).items():
            target = results[model]
            passed = target / "passed"
            passed.unlink(missing_ok=True)
            result, opt = _run(folder / f"{model}.fmu", folder, model)
            write_text(target / f"{model}_out.csv", _csv(result))
            problem = _problem(result, read_csv(str(folder / f"{model}_ref.csv")), opt)
            outcome[fmi, model] = problem is None
            if problem is None:
                write_text(passed, "")
            if verbose:
                print(f"import check FMI {fmi} {model}: "
                      f"{'passed' if problem is None else problem}")
    return outcome


def validate(out: Path) -> list[str]:
    """FMPy's cross-check validation of the package: every problem found (none: valid).

    The FMI 2.0 tree by ``validate_repo``; the FMI 3.0 tree, which that walk skips, by
    ``validate_test_fmu`` and ``validate_cross_check_result`` on each model folder
    (see the module's docstring).
    """
    from fmpy.cross_check.validate_vendor_repo import (validate_cross_check_result,
                                                       validate_repo, validate_test_fmu)
    _, _, problems = validate_repo(str(out))
    for folder in model_dirs(out, fmi="3.0").values():
        problems += validate_test_fmu(str(folder))
    for folder in model_dirs(out, "results", "3.0").values():
        problems += validate_cross_check_result(str(folder))
    return problems


def main(argv=None, prog: str = "python -m scenarios.cross_check") -> int:
    parser = Parser(prog, __doc__.splitlines()[0], f"{prog} --out results/cross-check")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS / "cross-check")
    parser.add_argument("--fmus", type=Path, default=DEFAULT_FMUS / "native",
                        help="folder of the native FMI 2.0 FMUs (default fmus/native)")
    parser.add_argument("--fmi3", type=Path, default=DEFAULT_FMUS / "fmi3",
                        help="folder of the FMI 3.0 FMUs (default fmus/fmi3)")
    parser.add_argument("--check", action="store_true",
                        help="only re-run the import check and the validation on an "
                             "existing package")
    args = parser.parse_args(argv)
    quiet(args.verbose)
    try:
        if not args.check:
            for folder, fmi in ((args.fmus, "2.0"), (args.fmi3, "3.0")):
                find_fmus(folder, fmi)                   # both there before any writing
            export(args.fmus, args.out)
            export(args.fmi3, args.out, fmi="3.0")
        outcome = import_check(args.out)
    except (FileNotFoundError, ValueError) as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 1
    problems = validate(args.out)
    for problem in problems:
        print(f"{prog}: {' '.join(problem.split())}", file=sys.stderr)
    return 0 if all(outcome.values()) and not problems else 1


if __name__ == "__main__":
    raise SystemExit(main())
