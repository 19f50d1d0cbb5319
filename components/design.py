"""The Idob design of a process from its plant file (DESIGN 13), and its loop analysis.

For each loop ``i`` it prints the nominal diagonal element ``g_ii``, its right-half-plane
zeros, relative degree and low-pass order, the loop direction (the sign of ``g_ii(0)``)
and Eq. (1)'s filters ``q`` and ``F_y`` as polynomials at an alpha. It first prints the
recommendation tables of :mod:`components.analysis.recommend` on that plant (the robust
bound against its ``[real]`` table or the corners of its stated spread, the coupled
sampled-loop and noise bounds, and the recommended alpha with its reason), and the
filters are shown at the recommended alpha of the first outer loop asked for. For a
plant other than the paper's it says which settings the analysis took and from where
(:data:`SETTINGS`): the MPC's model is that plant's nominal matrix, and the fuzzy loop's
gains do not enter its small-signal bound.

Every bound, the MpcPrefilter's model and the gain tuning take an element in either form
(section 5's or DESIGN 13's coefficients), so a plant in coefficient form is analysed and
configured as any other.

    python -m components.design plants/wood_berry.toml
    idobfuzzy design plants/grinding_circuit.toml --outer mpc
    idobfuzzy design --from-step-test step_test.csv     # identify, write step_test.toml, design
    idobfuzzy design --from-fmu Plant.fmu --write plants/mine.toml   # the steps run on an FMU
    idobfuzzy design plants/wood_berry.toml --configure configured/ [--gains wb_gains.json]

``--configure DIR`` writes each outer loop asked for at its recommended alphas as a
parameter table and an ``.ssp`` per FMU set (:mod:`components.configure`); the fuzzy loop
of a plant other than the paper's needs ``--gains`` tuned on it (``idobfuzzy tune --plant``)
and is otherwise not written (exit status 3, with the reason).

``--from-step-test`` fits each element (:mod:`components.step_test`), prints the chosen
structure, the parameters and the step-response errors, writes the plant file and
designs on it as on any other plant.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

from .configure import ConfigureError, read_gains
from .plant_file import DEFAULT_PLANT, Element, Plant, PlantFileError, load_plant
from .runtime.idob_design import IdobDesign, design_eq1
from .runtime.plant import NOMINAL, REAL
from .step_test import StepTestError

__all__ = ["polynomial", "idob_lines", "is_paper_plant", "main"]

#: the exit status when the design is printed but a loop asked for could not be configured
NOT_ANALYSED = 3
#: what the analysis of a plant other than the paper's takes, and from where
SETTINGS = ("Settings of the analysis: the fuzzy outer loop enters through its linearisation "
            "at the origin, which is zero for the paper's rule base, so its gains and loop "
            "directions do not enter the small-signal bounds (large signals need the alpha "
            "sweep); the MPC's model is this plant's nominal matrix, and its T = 5 s, Np = "
            "60, Nc = 20 and weights WY = 2, WU = 4 are the paper's, not tuned for this "
            "plant.")


def polynomial(coefficients, variable: str = "s") -> str:
    """A polynomial as text, e.g. ``[24, 21.2, 1]`` as ``"24 s^2 + 21.2 s + 1"``.

    Parameters
    ----------
    coefficients : sequence of float
        Highest power first; zero terms are left out (6 significant digits each).
    variable : str
        The variable's name.

    Returns
    -------
    str
    """
    c = [float(v) for v in coefficients]
    terms = []
    for k, value in enumerate(c):
        power = len(c) - 1 - k
        if value == 0.0 and len(c) > 1:
            continue
        digits = f"{abs(value):.6g}"
        monomial = "" if power == 0 else variable if power == 1 else f"{variable}^{power}"
        body = monomial if digits == "1" and monomial else f"{digits} {monomial}".strip()
        sign = "-" if value < 0.0 else "+"
        terms.append((sign, body))
    if not terms:
        return "0"
    first_sign, first = terms[0]
    text = ("-" if first_sign == "-" else "") + first
    return text + "".join(f" {sign} {body}" for sign, body in terms[1:])


def _ratio(num, den, delay: float = 0.0) -> str:
    dead = f" e^(-{delay:g} s)" if delay else ""
    return f"({polynomial(num)}){dead} / ({polynomial(den)})"


def idob_lines(name: str, element: Element, alpha: float, why: str) -> list[str]:
    """The printed design of the Idob on one element.

    Parameters
    ----------
    name : str
        The element's name (``"g11"``), also in any error message.
    element : Element
        The nominal element the Idob is designed on.
    alpha : float
        The low-pass time constant in s.
    why : str
        Where ``alpha`` came from, printed beside it.

    Returns
    -------
    list of str
        The lines: the element, its RHP zeros, relative degree and order, the loop
        direction, ``q``, ``F_y`` and the predicted ISE of a unit output step
        (:func:`components.analysis.ise.predicted_ise`).
    """
    from .analysis.ise import predicted_ise
    design: IdobDesign = design_eq1(element.num, element.den, element.delay, alpha, name=name)
    degree = len(design.denominator) - len(design.numerator)
    zeros = ", ".join(f"{z:.6g}" for z in design.rhp_zeros) or "none"
    direction = "+1" if element.gain > 0 else "-1"
    return [f"  {name} = {_ratio(element.num, element.den, element.delay)}",
            f"  RHP zeros: {zeros}; relative degree {degree}; order {design.order}"
            f"{' (the relative degree)' if design.order == max(1, degree) else ''}",
            f"  loop direction {direction} (the sign of {name}(0) = {element.gain:.6g})",
            f"  at alpha = {alpha:.4g} s ({why}):",
            f"    q   = {_ratio(design.fu_num, design.fu_den, design.delay)}",
            f"    F_y = {_ratio(design.fy_num, design.fy_den)}",
            f"    predicted ISE of a unit output step: {predicted_ise(design):.6g}"]


def is_paper_plant(plant: Plant) -> bool:
    """Whether the file's nominal and real matrices are exactly the paper's (``NOMINAL``,
    ``REAL``): the only plant whose outer-loop settings are derived so far."""
    return plant.paper_parameters("nominal") == NOMINAL and plant.paper_parameters("real") == REAL


def _identified(source: Path, plant_path: Path | None, fmu_options=None) -> Path:
    """Fit the step test of ``source`` (a CSV file, or with ``fmu_options`` a plant FMU run
    by :func:`components.step_test.run_on_fmu`, its record kept as ``<plant>.csv``), print
    each element's fit, write the plant file (``plant_path``, default the source's name with
    ``.toml``); its path."""
    from .atomic import write_text
    from .plant_file import plant_from_text
    from .step_test import identify, plant_toml, read_step_test, run_on_fmu, write_step_test
    plant_path = plant_path or source.with_suffix(".toml")
    if fmu_options is None:
        data = read_step_test(source)
    else:                                   # the record is kept even if the fit fails
        data = run_on_fmu(source, **fmu_options)
        write_step_test(plant_path.with_suffix(".csv"), data)
        print(f"ran the step test on {source}: {plant_path.with_suffix('.csv')}")
    fits = identify(data)
    name = re.sub(r"[^A-Za-z0-9_-]", "_", source.stem) or "identified"
    print(f"identified from {source}:")
    for element, fit in fits.items():
        p = fit.parameters
        print(f"  {element}: {fit.structure:<10} K = {p.K:.6g}, zero = {p.zero:.6g}, T1 = "
              f"{p.T1:.6g}, T2 = {p.T2:.6g}, delay = {p.delay:.6g}; RMS error {fit.rms:.3g}, "
              f"largest {fit.max_error:.3g}" + (f" ({100 * fit.max_error / abs(fit.final):.2g} % "
                                                f"of the final value)" if fit.final else ""))
    text = plant_toml(name, fits, str(source))
    plant_from_text(text, plant_path)        # the rules of any plant file, before writing
    write_text(plant_path, text)
    print(f"wrote {plant_path}\n")
    return plant_path


def main(argv=None, prog: str = "python -m components.design") -> int:
    """Print the recommendation tables and the Idob design of the plant file's loops; 0, or
    :data:`NOT_ANALYSED` when ``--configure`` could not configure a loop asked for."""
    from .commands import Parser, quiet
    parser = Parser(prog, "the Idob design of each loop of a plant file, with the recommended "
                    "alpha", f"{prog} plants/wood_berry.toml")
    parser.add_argument("plant", nargs="?", default=None,
                        help="the plant file (default: plants/grinding_circuit.toml)")
    parser.add_argument("--from-step-test", type=Path, metavar="CSV",
                        help="identify the plant from a step test (columns time, u1, u2, y1, "
                             "y2; components/step_test.py), write it as a plant file, design "
                             "on it")
    parser.add_argument("--from-fmu", type=Path, metavar="PLANT.fmu",
                        help="run the step test on this FMI co-simulation plant FMU, then as "
                             "--from-step-test (the record is kept beside the plant file)")
    parser.add_argument("--fmu-names", nargs=4, metavar=("U1", "U2", "Y1", "Y2"),
                        help="the FMU's variables for u1 u2 y1 y2 (default: those names)")
    parser.add_argument("--step-sizes", nargs=2, type=float, metavar=("DU1", "DU2"),
                        help="the steps of u1 and u2 (default 1 1)")
    parser.add_argument("--horizon", type=float, metavar="S",
                        help="seconds recorded after each step (default 200)")
    parser.add_argument("--write", type=Path, metavar="PLANT.toml",
                        help="where --from-step-test or --from-fmu writes the plant file "
                             "(default: the source's name with .toml)")
    parser.add_argument("--outer", nargs="+", choices=("fuzzy", "mpc"), default=["fuzzy", "mpc"],
                        help="the outer loops of the analysis (default both)")
    parser.add_argument("--configure", type=Path, metavar="DIR",
                        help="write each outer loop at its recommended alphas: a parameter "
                             "table and an .ssp per FMU set (components/configure.py)")
    parser.add_argument("--gains", type=Path, metavar="JSON",
                        help="the fuzzy gains of --configure: a result of idobfuzzy tune "
                             "--plant on this plant (the paper's plant: DEFAULT_GAINS)")
    parser.add_argument("--fmus", type=Path, default=Path("fmus"),
                        help="the FMU folder of --configure (python: DIR, native: DIR/native)")
    args = parser.parse_args(argv)
    quiet(args.verbose)
    if args.gains is not None and (args.configure is None or "fuzzy" not in args.outer):
        parser.error("--gains belongs to --configure of the fuzzy loop (--outer fuzzy)")
    sources = [s for s in (args.plant, args.from_step_test, args.from_fmu) if s is not None]
    if len(sources) > 1:
        parser.error("give one of a plant file, --from-step-test and --from-fmu")
    fmu_options = {"names": args.fmu_names, "sizes": args.step_sizes, "horizon": args.horizon}
    if args.from_fmu is None:
        given = [f"--{k.replace('_', '-')}" for k in ("fmu_names", "step_sizes", "horizon")
                 if getattr(args, k) is not None]
        if given:
            parser.error(f"{given[0]} belongs to --from-fmu")
    if args.write is not None and args.from_fmu is None and args.from_step_test is None:
        parser.error("--write belongs to --from-step-test or --from-fmu")
    try:
        if args.from_fmu is not None:
            path = _identified(args.from_fmu, args.write, {
                k: v for k, v in fmu_options.items() if v is not None})
        elif args.from_step_test is not None:
            path = _identified(args.from_step_test, args.write)
        else:
            path = args.plant or DEFAULT_PLANT
        plant = load_plant(path)
        gains = None if args.gains is None else read_gains(args.gains, plant)
    except (PlantFileError, StepTestError, ConfigureError) as error:
        parser.error(str(error))
    print(f"{plant.title} ({plant.path})")
    from .analysis.recommend import print_plant_recommendations
    if not is_paper_plant(plant):
        source = plant.robust_source()
        print(textwrap.fill(f"{SETTINGS} {source[0].upper()}{source[1:]}.", 88))
    try:
        tables = print_plant_recommendations(args.outer, plant)
    except ValueError as error:             # no alpha is robust against the spread
        parser.error(f"{plant.path}: {error}")
    alphas = {r.loop: r.alpha for r in tables[args.outer[0]]}
    why = f"recommended for the {args.outer[0]} outer loop"
    for i in (1, 2):
        name = f"g{i}{i}"
        print(f"\nloop {i}: {plant.inputs[i - 1].name} -> {plant.outputs[i - 1].name}")
        print("\n".join(idob_lines(name, plant.nominal[name], alphas[i], why)))
    return 0 if args.configure is None else _configure(args, plant, tables, gains)


def _configure(args, plant: Plant, tables: dict, gains) -> int:
    """Write the configured loops of ``args.outer`` (:mod:`components.configure`); 0, or
    :data:`NOT_ANALYSED` if a loop could not be configured (its reason printed)."""
    from .configure import check_fmu_sets, loop_settings, write_loop
    from .cosim.description import FMU_SETS, fmu_folder
    status = 0
    fmu_sets = {fmu_set: fmu_folder(args.fmus, fmu_set) for fmu_set in FMU_SETS}
    try:
        check_fmu_sets(fmu_sets, args.outer)
    except FileNotFoundError as error:
        raise SystemExit(f"{args.configure}: nothing written: {error}") from None
    for outer in args.outer:
        alphas = {r.loop: r.alpha for r in tables[outer]}
        try:
            settings = loop_settings(plant, outer, alphas, is_paper_plant(plant), gains)
            written = write_loop(args.configure, plant, outer, settings, fmu_sets)
        except ConfigureError as error:
            print(f"\n{textwrap.fill(str(error), 88)}")
            status = NOT_ANALYSED
            continue
        except (FileNotFoundError, ValueError) as error:   # missing FMUs, a bad archive
            raise SystemExit(f"{args.configure}: {error}") from None
        source = "none" if outer == "mpc" else \
            f"from {args.gains}" if gains else "the paper's DEFAULT_GAINS (tuned on it)"
        print(f"\nIDOB-{outer.upper()} loop at alpha = {alphas[1]:.3g} s, {alphas[2]:.3g} s "
              f"(recommended for it); fuzzy gains: {source}; wrote "
              + ", ".join(str(p) for p in written))
        for i in (1, 2):
            print(f"  idob{i}: " + ", ".join(f"{k} = {v:g}" for k, v in settings[f"idob{i}"].items()
                                             if not isinstance(v, bool)))
    return status


if __name__ == "__main__":
    raise SystemExit(main())
