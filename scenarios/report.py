"""``results/REPORT.md``: metric tables, figures, and the paper's claims against our measurements.

The claims and their checks live in :mod:`scenarios.claims`; this module
reads every ``metrics.json`` (naming any file it cannot read), evaluates the
claims and writes the report atomically.
"""

from __future__ import annotations

from pathlib import Path

from components.atomic import write_text

from .claims import format_value, load_results, verdicts

__all__ = ["write_report", "fig6_iae_statement", "load_all"]


def _fmt(value) -> str:
    return format_value(value)


def fig6_iae_statement(all_metrics: dict) -> str:
    """The sentence on the Fig. 6 IAE, with the measured ratios."""
    s = all_metrics["sinusoidal_input_disturbance"]
    case = "idob_fuzzy_alpha15"
    ratios = [s.metric(case, o, "IAE") / s.metric("fuzzy", o, "IAE") for o in ("y1", "y2")]
    verb = "reduces" if all(r < 1 for r in ratios) else "does not reduce"
    return (f"In the Fig. 6 case IDOB-FUZZY ({s.case(case).label}) {verb} the IAE on both "
            f"outputs against FUZZY: IAE(IDOB-FUZZY)/IAE(FUZZY) = {ratios[0]:.2f} on y1 and "
            f"{ratios[1]:.2f} on y2.")


def _metric_table(scenario) -> list[str]:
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
    from components.runtime.plant import NOMINAL, REAL
    lines = ["## Design analysis (components/analysis)", ""]
    bounds = [robust_alpha_min(NOMINAL[f"g{i}{i}"], plants=[REAL[f"g{i}{i}"]]) for i in (1, 2)]
    lines.append(f"SISO robust stability against the real element (||q Delta|| < 1): alpha > "
                 f"{bounds[0]:.3g} s (loop 1), > {bounds[1]:.3g} s (loop 2). This is a "
                 f"continuous-time bound: it needs H well below alpha.")
    ise = [predicted_ise(design_idob(*(getattr(NOMINAL[f"g{i}{i}"], f) for f in
                                       ("K", "zero", "T1", "T2", "delay")), DEFAULT_ALPHA))
           for i in (1, 2)]
    lines.append(f"Predicted ISE of a unit output step under the nominal Idob at alpha = "
                 f"{DEFAULT_ALPHA:g} s: {ise[0]:.4g} (loop 1), {ise[1]:.4g} (loop 2) = delay + "
                 f"2/z + alpha/2.")
    if "alpha_sweep" in all_metrics:
        sweep = all_metrics["alpha_sweep"]
        lines += ["", f"Coupled sampled loop (H = {sweep['step_size']:g} s): unstable below "
                  f"alpha = {sweep['predicted_alpha_min']:.3g} s on both loops; the co-simulation "
                  f"sweep finds {_fmt(sweep['simulated_alpha_min'])} s for small steps and "
                  f"{_fmt(sweep.get('simulated_alpha_min_large_signal'))} s for steps of "
                  f"{sweep['large_amplitude']:g} (the fuzzy PI is flat at the origin, so only "
                  f"large signals feel its gain).", "", f"![alpha sweep](alpha_sweep/"
                  f"{sweep['figure']})"]
    lines += ["", "Recommended alpha per loop:", "", "```", format_table(recommend_alpha()), "```", ""]
    if "monte_carlo" in all_metrics:
        mc = all_metrics["monte_carlo"]
        lines += [f"## Monte Carlo ({mc['samples']} plants, parameters x U[{1 - mc['spread']:g}, "
                  f"{1 + mc['spread']:g}], seed {mc['seed']}, Fig. 6 case)", "",
                  "| scheme | stable | median IAE y1 | median IAE y2 | p90 IAE y1 | p90 IAE y2 |",
                  "|---|---|---|---|---|---|"]
        for scheme, label in (("idob_fuzzy", "IDOB-FUZZY"), ("fuzzy", "FUZZY")):
            s = mc[scheme]
            cells = [_fmt(s[o][k]) if s[o] else "-" for k in ("median",) for o in ("IAE_y1", "IAE_y2")]
            cells += [_fmt(s[o]["p90"]) if s[o] else "-" for o in ("IAE_y1", "IAE_y2")]
            lines.append(f"| {label} | {s['stable']}/{s['samples']} | " + " | ".join(cells) + " |")
        if mc.get("failed_samples"):
            lines += ["", f"Failed samples: {mc['failed_samples']}"]
        lines += ["", f"![Monte Carlo](monte_carlo/{mc['figure']})", ""]
    return lines


def load_all(results: Path, scenarios: list[str]) -> dict:
    """Every results folder that exists; ``ValueError`` names a file it cannot read."""
    return {name: m for name in list(scenarios) + ["alpha_sweep", "monte_carlo"]
            if (m := load_results(results, name)) is not None}


def write_report(results: Path, scenarios: list[str]) -> Path:
    """Write ``results/REPORT.md`` from the scenarios' metrics and figures."""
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
    if "sinusoidal_input_disturbance" in all_metrics:
        try:
            lines += ["## Headline", "", fig6_iae_statement(all_metrics), ""]
        except KeyError as error:
            lines += ["## Headline", "", f"error: {error}", ""]
    lines += ["## The paper's claims against our measurements", "",
              "| source | claim | measured | verdict |", "|---|---|---|---|"]
    for claim, measured, holds in verdicts(all_metrics):
        verdict = "not run" if holds is None else "holds" if holds else \
            ("error" if measured.startswith("error:") else
             f"does not hold, because {claim.reason}")
        cells = [claim.source, claim.text, measured, verdict]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines.append("")
    lines += _analysis_section(all_metrics)
    for name, scenario in all_metrics.items():
        if name in ("alpha_sweep", "monte_carlo"):
            continue
        lines += [f"## {scenario.title}", "", f"`results/{name}/`, {scenario.stop_time:g} s "
                  f"at H = {scenario.step_size:g} s.", ""]
        lines += _metric_table(scenario) + [""]
        for what, error in scenario.errors.items():
            lines.append(f"Error in {what}: {error}")
        for figure in scenario.figures:
            lines.append(f"![{figure}]({name}/{figure})")
        lines.append("")
    return write_text(results / "REPORT.md", "\n".join(lines))
