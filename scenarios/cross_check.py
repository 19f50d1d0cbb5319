"""An FMI cross-check package of the native FMUs (issue 12, deliverable 5).

Writes, in the layout of the FMI cross-check rules (``fmi-cross-check`` repository),

- ``fmus/2.0/cs/linux64/IDOB-FUZZY-cosim/<version>/<Model>/`` with ``<Model>.fmu`` (the
  native FMU), ``<Model>_in.csv`` (for FMUs with inputs), ``<Model>_ref.opt``,
  ``<Model>_ref.csv`` (every output, simulated with FMPy from that ``_in.csv`` and
  ``_ref.opt``) and ``ReadMe.md``;
- the import check: ``results/2.0/cs/linux64/FMPy/<fmpy version>/IDOB-FUZZY-cosim/<version>/
  <Model>/`` with ``<Model>_out.csv`` and, only when that run reproduces ``_ref.csv`` (within
  the rules' band and within 1e-12), an empty ``passed`` file; a stale one is removed.

The reference runs use every parameter's default (the rules set no parameters), so
Excitation gives zeros; the inputs are sampled at every step, so a host that interpolates
linearly sees the same values at the communication points. ``IdobFuzzyLoop`` (the container,
when built) is checked too. Every file is written atomically. Then
``python -m fmpy.cross_check.validate_vendor_repo results/cross-check`` reports no problem.

Run ``python -m scenarios.cross_check [--out results/cross-check] [--fmus fmus/native]
[--check]`` (``--check``: only re-run the import check on an existing package).
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.cross_check")

import shutil
import sys
import tomllib
from pathlib import Path

import numpy as np

from components.atomic import atomic_path, write_text
from components.commands import Parser, quiet

from .api import DEFAULT_FMUS, DEFAULT_RESULTS, ROOT

__all__ = ["TOOL", "VERSION", "EXPERIMENTS", "model_dirs", "export", "import_check", "main"]

TOOL = "IDOB-FUZZY-cosim"
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
PLATFORM = "linux64"
#: relative tolerance of the import check beyond the rules' band
TOLERANCE = 1e-12


def _step(t, at, size=1.0):
    return np.where(t >= at, size, 0.0)


#: model -> (stop time in s, step size in s, input name -> signal of t)
EXPERIMENTS = {
    "Excitation": (10.0, 0.1, {}),
    "GrindingCircuit": (150.0, 0.1, {
        "u1": lambda t: _step(t, 5.0), "u2": lambda t: 0.5 * np.sin(0.05 * t),
        "d_in1": lambda t: _step(t, 60.0, 0.1), "d_out2": lambda t: _step(t, 100.0, -0.05),
        "n1": lambda t: 0.001 * np.sin(2.0 * t)}),
    "FuzzyPrefilter": (60.0, 0.1, {
        "r": lambda t: _step(t, 5.0),
        "y": lambda t: np.where(t >= 5.0, 1.0 - np.exp(-np.maximum(t - 5.0, 0.0) / 10.0), 0.0)}),
    "Idob": (100.0, 0.1, {
        "u0": lambda t: _step(t, 5.0), "y": lambda t: 0.2 * np.sin(0.1 * t)}),
    "IdobFuzzyLoop": (200.0, 0.1, {
        "d_in1": lambda t: 0.1 * np.sin(0.01 * t), "d_in2": lambda t: 0.1 * np.sin(0.01 * t),
        "r1": lambda t: _step(t, 100.0, 0.01)}),
}


def model_dirs(out: Path, section: str = "fmus") -> dict[str, Path]:
    """model -> its folder in the ``fmus`` tree or (``section="results"``) the FMPy results tree."""
    import fmpy
    out = Path(out)
    if section == "fmus":
        base = out / "fmus" / "2.0" / "cs" / PLATFORM / TOOL / VERSION
    else:
        base = (out / "results" / "2.0" / "cs" / PLATFORM / "FMPy" / fmpy.__version__
                / TOOL / VERSION)
    return {model: base / model for model in EXPERIMENTS}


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


def _readme(model, md, stop, step, inputs) -> str:
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    return (f"# {model}\n\n{md.description or ''}\n\n"
            f"Exported by {TOOL} {VERSION} (native C FMU, FMI 2.0 co-simulation, no runtime "
            f"dependency; binaries for linux64, win64 and darwin64, sources in `sources/`).\n\n"
            f"- Experiment: 0 to {stop} s, fixed communication step {step} s, every parameter "
            f"at its default.\n"
            f"- Inputs (`{model}_in.csv`): {', '.join(inputs) or 'none'}, sampled at every step.\n"
            f"- Reference (`{model}_ref.csv`): {', '.join(outputs)}, simulated with FMPy "
            f"(`fmpy.simulate_fmu`, step size = output interval = StepSize of "
            f"`{model}_ref.opt`).\n\n"
            f"Reproduce: `python -m scenarios.cross_check` in the project.\n")


def export(fmu_dir: Path, out: Path, verbose: bool = True) -> dict[str, Path]:
    """Write the ``fmus`` tree of the package; return model -> folder.

    Parameters
    ----------
    fmu_dir : Path
        Folder of the native FMUs (``fmus/native``); ``IdobFuzzyLoop`` is skipped if absent.
    out : Path
        The package's root (``results/cross-check``).

    Raises
    ------
    FileNotFoundError
        If one of the four block FMUs is missing.
    """
    from fmpy import read_model_description
    written = {}
    for model, folder in model_dirs(out).items():
        fmu = Path(fmu_dir) / f"{model}.fmu"
        if not fmu.is_file():
            if model == "IdobFuzzyLoop":
                continue
            raise FileNotFoundError(f"{fmu} not found (run python build_fmus.py)")
        stop, step, signals = EXPERIMENTS[model]
        md = read_model_description(str(fmu))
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
        write_text(folder / "ReadMe.md", _readme(model, md, stop, step, inputs))
        written[model] = folder
        if verbose:
            print(f"exported {folder} ({len(result)} samples)")
    return written


def import_check(out: Path, verbose: bool = True) -> dict[str, bool]:
    """Re-run every exported FMU with FMPy; write ``_out.csv`` and, if it matches, ``passed``.

    Returns
    -------
    dict
        model -> True if ``_ref.csv`` was reproduced (``passed`` written).
    """
    from fmpy.cross_check import validate_result
    from fmpy.util import read_csv
    outcome = {}
    results = model_dirs(out, "results")
    for model, folder in model_dirs(out).items():
        if not (folder / f"{model}.fmu").is_file():
            continue
        target = results[model]
        passed = target / "passed"
        passed.unlink(missing_ok=True)
        result, opt = _run(folder / f"{model}.fmu", folder, model)
        write_text(target / f"{model}_out.csv", _csv(result))
        reference = read_csv(str(folder / f"{model}_ref.csv"))
        problem = validate_result(result=result, reference=reference,
                                  t_start=opt["StartTime"], t_stop=opt["StopTime"])
        if problem is None:
            for name in reference.dtype.names:
                ref = reference[name]
                if len(result) != len(ref) or name not in result.dtype.names:
                    problem = f"{name}: {len(result)} samples, {len(ref)} in the reference"
                    break
                error = float(np.max(np.abs(result[name] - ref)))
                if error > TOLERANCE * max(1.0, float(np.max(np.abs(ref)))):
                    problem = f"{name} differs from the reference by {error:.3g}"
                    break
        outcome[model] = problem is None
        if problem is None:
            write_text(passed, "")
        if verbose:
            print(f"import check {model}: {'passed' if problem is None else problem}")
    return outcome


def main(argv=None, prog: str = "python -m scenarios.cross_check") -> int:
    parser = Parser(prog, __doc__.splitlines()[0], f"{prog} --out results/cross-check")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS / "cross-check")
    parser.add_argument("--fmus", type=Path, default=DEFAULT_FMUS / "native",
                        help="folder of the native FMUs (default fmus/native)")
    parser.add_argument("--check", action="store_true",
                        help="only re-run the import check on an existing package")
    args = parser.parse_args(argv)
    quiet(args.verbose)
    try:
        if not args.check:
            export(args.fmus, args.out)
        outcome = import_check(args.out)
    except (FileNotFoundError, ValueError) as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 1
    if not outcome:
        print(f"{prog}: no exported FMU under {args.out}", file=sys.stderr)
        return 1
    return 0 if all(outcome.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
