"""``results/REPORT.md``: metric tables, figures, and the paper's claims against our measurements.

The claims and their checks live in :mod:`scenarios.paper.claims`; this module
reads every ``metrics.json`` (naming any file it cannot read), evaluates the
claims and writes the report atomically.
"""

from __future__ import annotations

from pathlib import Path

from components.atomic import write_text

from .claims import CLAIM_SCHEMES, verdicts
from .measurement_noise import below_bound_keys
from ..plant_setup import PAPER_SETUP, PlantSetup
from ..results_view import format_value, load_results
from ..schemes import MPC_RECOMMENDED_ALPHA, SCHEMES

__all__ = ["write_report", "headline", "metric_table", "scenario_sections",
           "sweep_section", "monte_carlo_section", "load_all", "main"]


def _fmt(value) -> str:
    return format_value(value)


#: what the headline asks of each outer loop: does the Idob help here?
HEADLINE_SCENARIOS = (("step_output_disturbance", "output steps (Fig. 4)"),
                      ("sinusoidal_input_disturbance", "input sines (Fig. 6)"))
#: the outer loops of the headline: both paper schemes, and the span-2 fuzzy PI
HEADLINE_SCHEMES = CLAIM_SCHEMES + ("fuzzy_span2",)


def _ratio(value) -> str:
    return "not finite" if value is None else f"{value:.2f}"


def _helps(scenario, scheme, below_bound: set) -> str:
    ratios = {}
    for case in scheme.idob_keys(scenario.cases):
        if case in below_bound:
            continue
        values = [scenario.metric(case, o, "IAE") for o in ("y1", "y2")]
        base = [scenario.metric(scheme.key, o, "IAE") for o in ("y1", "y2")]
        # no ratio without a baseline error (a run cut short before its event has IAE 0)
        ratios[case] = [None if v is None or not b else v / b for v, b in zip(values, base)]
    helped = [c for c, r in ratios.items() if all(x is not None and x < 1 for x in r)]
    verdict = ("helps at every alpha" if len(helped) == len(ratios) else
               "does not help at any alpha" if not helped else
               "helps only at " + ", ".join(scenario.case(c).label.split(", ")[-1] for c in helped))
    shown = ", ".join(f"{_ratio(r[0])} / {_ratio(r[1])} ({scenario.case(c).label.split(', ')[-1]})"
                      for c, r in ratios.items())
    return f"the Idob {verdict}: IAE({scheme.label}) / IAE({scheme.baseline_label}) = {shown} " \
           f"on y1 / y2"


#: the outer loops of the alpha sweep, as the report names them
SWEEP_LOOPS = (("fuzzy", "IDOB-FUZZY (fuzzy PI linearised at the origin)"),
               ("mpc", "IDOB-MPC (exact)"),
               ("fuzzy_span2", "IDOB-FUZZY span 2 (slope 3/2 at the origin, its own gains)"))


def headline(all_metrics: dict, plant: PlantSetup = PAPER_SETUP) -> list[str]:
    """One line per outer loop that runs on ``plant``: does the Idob help for output steps
    and for input sines? (The cases at the alpha below the bound are left out.)"""
    lines, below_bound = [], below_bound_keys(plant)
    for name in HEADLINE_SCHEMES:
        if not plant.runs(name):
            continue
        scheme = SCHEMES[name]
        parts = []
        for scenario, what in HEADLINE_SCENARIOS:
            if scenario not in all_metrics:
                continue
            try:
                parts.append(f"for {what} {_helps(all_metrics[scenario], scheme, below_bound)}")
            except KeyError as error:
                parts.append(f"for {what} error: {error}")
        if parts:
            lines.append(f"- **{scheme.label} against {scheme.baseline_label}**: "
                         + "; ".join(parts) + ".")
    return lines


def metric_table(scenario) -> list[str]:
    """The metrics of every case of ``scenario`` (its ``metrics.json``) as a Markdown table."""
    keys = ["IAE", "ISE", "peak_deviation", "settling_time", "total_variation_u"]
    if any(r.metrics and r.metrics["y1"].rms_d_hat_minus_d_in is not None
           for r in scenario.cases.values()):
        keys.append("rms_d_hat_minus_d_in")
    lines = ["| scheme | output | " + " | ".join(keys) + " | stability |",
             "|---|---|" + "---|" * (len(keys) + 1)]
    for record in scenario.cases.values():
        if not record.metrics:
            lines.append(f"| {record.label} | - | failed: "
                         f"{(record.error or '').splitlines()[0]} |")
            continue
        for out in ("y1", "y2"):
            values = [_fmt(getattr(record.metrics[out], k)) for k in keys]
            lines.append(f"| {record.label} | {out} | " + " | ".join(values)
                         + f" | {record.stability} |")
    return lines


def _analysis_section(all_metrics: dict) -> list[str]:
    from components.analysis.ise import predicted_ise
    from components.analysis.recommend import format_table, recommend_alpha
    from components.analysis.robustness import robust_alpha_min
    from components.runtime.idob import DEFAULT_ALPHA, design_idob
    from components.runtime.plant import FIELDS, NOMINAL, REAL

    lines = ["## Design analysis (components/analysis)", ""]
    bounds = [robust_alpha_min(NOMINAL[f"g{i}{i}"], plants=[REAL[f"g{i}{i}"]]) for i in (1, 2)]
    lines.append(f"SISO robust stability against the real element (||q Delta|| < 1): alpha > "
                 f"{bounds[0]:.3g} s (loop 1), > {bounds[1]:.3g} s (loop 2). This is a "
                 f"continuous-time bound: it needs H well below alpha.")
    ise = [predicted_ise(design_idob(*(getattr(NOMINAL[f"g{i}{i}"], f) for f in FIELDS),
                                       DEFAULT_ALPHA))
           for i in (1, 2)]
    lines.append(f"Predicted ISE of a unit output step under the nominal Idob at alpha = "
                 f"{DEFAULT_ALPHA:g} s: {ise[0]:.4g} (loop 1), {ise[1]:.4g} (loop 2) = delay + "
                 f"2/z + alpha/2.")
    if "alpha_sweep" in all_metrics:
        lines += [""] + sweep_section(all_metrics["alpha_sweep"])
    for name in CLAIM_SCHEMES:
        lines += ["", f"Recommended alpha per loop, {SCHEMES[name].label} (each loop on its "
                  f"own bounds, the coupled loop checked along their ray):", "", "```",
                  format_table(recommend_alpha(outer=name)), "```", "",
                  f"One alpha for both loops, {SCHEMES[name].label} (the coupled loop "
                  f"checked on the diagonal" + ("; the scenarios' case `idob_mpc_alpha"
                                                f"{MPC_RECOMMENDED_ALPHA:g}` is this value "
                                                "rounded up" if name == "mpc" else "")
                  + "):", "", "```",
                  format_table(recommend_alpha(outer=name, equal=True)), "```", ""]
    if "monte_carlo" in all_metrics:
        lines += monte_carlo_section(all_metrics["monte_carlo"])
    return lines


def sweep_section(sweep: dict) -> list[str]:
    """The alpha sweep's table (predicted against simulated bounds) and figures, from its
    ``metrics.json``."""
    lines = [f"Coupled sampled loop (H = {sweep['step_size']:g} s), both loops' alpha "
             f"equal, against the co-simulation sweep (grid ratio {sweep['grid_ratio']:g}):", "",
             "| outer loop | predicted alpha_min (s) | simulated, steps of "
             f"{sweep['small_amplitude']:g} | simulated, steps of {sweep['large_amplitude']:g} |",
             "|---|---|---|---|"]
    figures = []
    for name, how in SWEEP_LOOPS:
        if name in sweep:
            loop = sweep[name]
            lines.append(f"| {how} | {_fmt(loop['predicted_alpha_min'])} | "
                         f"{_fmt(loop['simulated_alpha_min'])} | "
                         f"{_fmt(loop.get('simulated_alpha_min_large_signal'))} |")
            figures.append(f"![alpha sweep, {name}](alpha_sweep/{loop['figure']})")
    return lines + ["", "The paper's fuzzy PI is flat at the origin, so only large signals feel "
                    "its gain; the MPC is linear, so its prediction is exact.", ""] + figures


def monte_carlo_section(mc: dict) -> list[str]:
    """The Monte Carlo study's section from its ``metrics.json`` (the alphas of the plant
    it ran on: its ``alphas``, else the paper's)."""
    from ..studies.monte_carlo import SCHEMES as MC_SCHEMES
    alphas = mc.get("alphas") or PAPER_SETUP.recommended
    lines = [f"## Monte Carlo ({mc['samples']} plants, parameters x U[{1 - mc['spread']:g}, "
             f"{1 + mc['spread']:g}], seed {mc['seed']}, Fig. 6 case)", "",
             "| scheme | stable | median IAE y1 | median IAE y2 | p90 IAE y1 | p90 IAE y2 |",
             "|---|---|---|---|---|---|"]
    for scheme, chosen in MC_SCHEMES.items():
        if scheme not in mc:
            continue
        s, label = mc[scheme], f"{chosen.label}" + (f" (alpha {alphas[chosen.outer]:g} s)"
                                                    if chosen.idob else "")
        cells = [_fmt(s[o][k]) if s[o] else "-" for k in ("median",) for o in ("IAE_y1", "IAE_y2")]
        cells += [_fmt(s[o]["p90"]) if s[o] else "-" for o in ("IAE_y1", "IAE_y2")]
        lines.append(f"| {label} | {s['stable']}/{s['samples']} | " + " | ".join(cells) + " |")
    if mc.get("failed_samples"):
        lines += ["", f"Failed samples: {mc['failed_samples']}"]
    return lines + ["", f"![Monte Carlo](monte_carlo/{mc['figure']})", ""]


def load_all(results: Path, scenarios: list[str]) -> dict:
    """Every results folder that exists; ``ValueError`` names a file it cannot read."""
    return {name: m for name in list(scenarios) + ["alpha_sweep", "monte_carlo"]
            if (m := load_results(results, name)) is not None}


def write_report(results: Path, scenarios: list[str], analysis: bool = True) -> Path:
    """Write ``results/REPORT.md`` from the scenarios' metrics and figures.

    ``analysis=False`` leaves out the design analysis, which does not depend on the
    runs and costs about ten seconds (the coupled loops' bounds of both outer loops).
    """
    results = Path(results)
    all_metrics = load_all(results, scenarios)
    lines = ["# IDOB-FUZZY reproduction report", "",
             "Generated by `python -m scenarios.run_all` from the runs in this folder "
             "(FMPy master, Gauss-Seidel, on the FMUs). Deviation variables; the paper's "
             "section IV is the reference. Settling time: 5 % band of the peak deviation "
             "after the event; \"not settled\" if still outside in the last 5 % of the run.",
             ""]
    interrupted = [n for n, m in all_metrics.items() if getattr(m, "interrupted", False)]
    if interrupted:
        lines += [f"**Interrupted runs** (partial): {', '.join(interrupted)}.", ""]
    top = headline(all_metrics)
    if top:
        lines += ["## Headline", "", "Does the Idob help its outer loop? (IAE ratios with / "
                  "without the Idobs, real plant)", ""] + top + [""]
    lines += ["## The paper's claims against our measurements", "",
              "Every claim is checked under both outer loops: IDOB-FUZZY against FUZZY, and "
              "IDOB-MPC against MPC.", "",
              "| source | scheme | claim | measured | verdict |", "|---|---|---|---|---|"]
    for claim, measured, holds in verdicts(all_metrics):
        verdict = "not run" if holds is None else "holds" if holds else \
            ("error" if measured.startswith("error:") else
             f"does not hold, because {claim.reason}")
        cells = [claim.source, SCHEMES[claim.scheme].label, claim.text, measured, verdict]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines.append("")
    if analysis:
        lines += _analysis_section(all_metrics)
    lines += scenario_sections(all_metrics, "results")
    return write_text(results / "REPORT.md", "\n".join(lines))


def scenario_sections(all_metrics: dict, folder: str) -> list[str]:
    """Each scenario's section: where its runs are (``<folder>/<name>/``), its metric table,
    its errors and its figures."""
    lines = []
    for name, scenario in all_metrics.items():
        if name in ("alpha_sweep", "monte_carlo"):
            continue
        lines += [f"## {scenario.title}", "", f"`{folder}/{name}/`, {scenario.stop_time:g} s "
                  f"at H = {scenario.step_size:g} s.", ""]
        lines += metric_table(scenario) + [""]
        for what, error in scenario.errors.items():
            lines.append(f"Error in {what}: {error}")
        for figure in scenario.figures:
            lines.append(f"![{figure}]({name}/{figure})")
        lines.append("")
    return lines


def main(argv=None, prog: str = "python -m scenarios.paper.report") -> int:
    """Write ``REPORT.md`` again from the runs already in a results folder (``--plant``: the
    plant's report in ``<out>/<plant>/``, :mod:`scenarios.plant_report`)."""
    from components.commands import Parser, quiet
    from ..plant_report import write_plant_report
    from ..plant_setup import add_plant_options, plant_setup_of
    from ..run_all import SCENARIOS
    parser = Parser(prog, "write REPORT.md from the runs in a results folder",
                    f"{prog} --out results")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[2] / "results",
                        help="the results folder (default results/)")
    add_plant_options(parser)
    args = parser.parse_args(argv)
    quiet(args.verbose)
    plant = plant_setup_of(parser, args)
    if not args.out.is_dir():
        again = "" if args.plant is None else f" --plant {args.plant}"
        raise FileNotFoundError(f"no results in {args.out}: run `idobfuzzy run{again}` first")
    if not plant.paper:        # the runs' settings must be this command's (--gains)
        import json
        for name in SCENARIOS:
            path = args.out / name / "metrics.json"
            ran = json.loads(path.read_text()).get("not_run") if path.is_file() else None
            if ran is not None and ran != dict(plant.not_run):
                parser.error(f"{path}: its runs left out {sorted(ran)}, these settings leave "
                             f"out {sorted(plant.not_run)}: give the --gains the runs had")
    written = write_report(args.out, list(SCENARIOS)) if plant.paper else \
        write_plant_report(args.out, list(SCENARIOS), plant, str(args.plant))
    print(f"wrote {written}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
