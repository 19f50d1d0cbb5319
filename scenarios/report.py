"""``results/REPORT.md``: metric tables, figures, and the paper's claims against our measurements.

Every claim of the paper's section IV is a :class:`Claim` with a check on
the scenarios' ``metrics.json``: the check returns what was measured and
whether the claim holds. A claim that does not hold carries the reason we
found when we analysed the runs (the report prints it only then).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .measurement_noise import UNSTABLE_ALPHA

__all__ = ["Claim", "CLAIMS", "write_report", "fig6_iae_statement"]


def _load(results: Path, name: str) -> dict | None:
    path = Path(results) / name / "metrics.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _m(scenario: dict, case: str, output: str, metric: str):
    return scenario["cases"][case]["metrics"][output][metric]


def _fmt(value) -> str:
    if value is None:
        return "not settled"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if value != 0.0 and (abs(value) >= 1e4 or abs(value) < 1e-3):
            return f"{value:.3g}"
        return f"{value:.4g}"
    return str(value)


def _settle(value) -> float:
    return math.inf if value is None else value


@dataclass(frozen=True)
class Claim:
    """A claim of the paper and how we check it.

    ``check(metrics by scenario) -> (measured text, holds)``; ``reason`` says
    why it does not hold in our reproduction.
    """

    source: str
    text: str
    check: Callable[[dict], tuple[str, bool]]
    reason: str


def _idob_cases(scenario: dict) -> list[str]:
    # the deliberately unstable case of the noise scenario is judged on its own
    return [k for k, c in scenario["cases"].items() if c["idob"] and c.get("metrics")
            and not k.endswith(f"_alpha{UNSTABLE_ALPHA:g}")]


def _compare(metric: str, better: Callable, scenario_name: str):
    def check(all_metrics):
        s = all_metrics[scenario_name]
        parts, ok = [], True
        for case in _idob_cases(s):
            for out in ("y1", "y2"):
                mine, base = _m(s, case, out, metric), _m(s, "fuzzy", out, metric)
                holds = better(mine, base)
                ok &= holds
                parts.append(f"{out} {s['cases'][case]['label']}: {_fmt(mine)} vs FUZZY "
                             f"{_fmt(base)}")
        return "; ".join(parts), ok
    return check


def _fig4_estimation(all_metrics):
    s = all_metrics["step_output_disturbance"]
    parts, ok = [], True
    for case in _idob_cases(s):
        err = s["scenario_metrics"][case]
        for i in (1, 2):
            rel = err[f"d_hat{i}_final_relative_error"]
            ok &= rel < 0.05
            parts.append(f"d_hat{i} {s['cases'][case]['label']}: final error "
                         f"{100 * rel:.1f} % of G(0)^-1 d_out")
    return "; ".join(parts), ok


def _alpha_speed(all_metrics):
    s = all_metrics["step_output_disturbance"]
    small, large = "idob_fuzzy_alpha15", "idob_fuzzy_alpha40"
    faster = all(_m(s, small, o, "IAE") < _m(s, large, o, "IAE") for o in ("y1", "y2"))
    rougher = all(_m(s, small, o, "total_variation_u") > _m(s, large, o, "total_variation_u")
                  for o in ("y1", "y2"))
    text = "; ".join(
        f"{o}: IAE {_fmt(_m(s, small, o, 'IAE'))} (alpha 15) vs {_fmt(_m(s, large, o, 'IAE'))} "
        f"(alpha 40), TV(u) {_fmt(_m(s, small, o, 'total_variation_u'))} vs "
        f"{_fmt(_m(s, large, o, 'total_variation_u'))}" for o in ("y1", "y2"))
    return text, faster and rougher


def _alpha_noise(all_metrics):
    s = all_metrics["measurement_noise"]["scenario_metrics"]
    small, large = s["idob_fuzzy_alpha15"], s["idob_fuzzy_alpha40"]
    noisier = all(small[f"u{i}_total_variation_noise_only"] >
                  large[f"u{i}_total_variation_noise_only"] for i in (1, 2))
    unstable = s.get(f"idob_fuzzy_alpha{UNSTABLE_ALPHA:g}", {})
    diverged = unstable.get("diverged", False)
    text = (f"TV(u1) over the noise-only stretch {_fmt(small['u1_total_variation_noise_only'])} "
            f"(alpha 15) vs {_fmt(large['u1_total_variation_noise_only'])} (alpha 40); "
            f"TV(u2) {_fmt(small['u2_total_variation_noise_only'])} vs "
            f"{_fmt(large['u2_total_variation_noise_only'])}; alpha = {UNSTABLE_ALPHA:g} diverged: "
            f"{_fmt(diverged)} (max |y| {_fmt(unstable.get('max_abs_y'))})")
    return text, noisier and diverged


def _fig6_estimation(all_metrics):
    s = all_metrics["sinusoidal_input_disturbance"]
    parts, ok = [], True
    for case in _idob_cases(s):
        for out, i in (("y1", 1), ("y2", 2)):
            rms = _m(s, case, out, "rms_d_hat_minus_d_in")
            ok &= rms < 0.1 * 0.1
            parts.append(f"RMS(d_hat{i} - d_in{i}) {s['cases'][case]['label']}: {_fmt(rms)} "
                         f"({100 * rms / 0.1:.0f} % of the amplitude 0.1)")
    return "; ".join(parts), ok


def _fig6_frequency(all_metrics):
    s = all_metrics["sinusoidal_input_disturbance"]["scenario_metrics"]
    base = s["fuzzy"]
    parts, ok = [], True
    for case, values in s.items():
        for i in (1, 2):
            w, w0 = values[f"y{i}_dominant_frequency_rad_s"], base[f"y{i}_dominant_frequency_rad_s"]
            ok &= abs(w - w0) <= 0.1 * w0
            if case != "fuzzy":
                parts.append(f"y{i} {case}: {_fmt(w)} rad/s vs FUZZY {_fmt(w0)} rad/s")
    return "; ".join(parts), ok


def _remark3(all_metrics):
    s = all_metrics["setpoint_tracking"]["scenario_metrics"]
    idob = s["real_idob_fuzzy"]
    plain = s["real_fuzzy"]
    ok = all(idob[f"y{i}_max_distance_from_nominal_fuzzy"] <
             plain[f"y{i}_max_distance_from_nominal_fuzzy"] for i in (1, 2))
    text = "; ".join(
        f"max |y{i} - y{i} nominal| {_fmt(idob[f'y{i}_max_distance_from_nominal_fuzzy'])} with "
        f"the Idobs vs {_fmt(plain[f'y{i}_max_distance_from_nominal_fuzzy'])} without; "
        f"from the nominal plant with the Idobs "
        f"{_fmt(idob.get(f'y{i}_max_distance_from_nominal_idob_fuzzy'))}" for i in (1, 2))
    return text, ok


def _remark4(all_metrics):
    s = all_metrics["measurement_noise"]["scenario_metrics"]
    parts, ok = [], True
    for case in ("idob_fuzzy_alpha15", "idob_fuzzy_alpha40"):
        for i in (1, 2):
            ratio = s[case][f"y{i}_std_noise_only"] / s[case][f"n{i}_std_noise_only"]
            ok &= ratio < 0.5
            parts.append(f"std(y{i}) / std(n{i}) {case}: {ratio:.2f}")
    return "; ".join(parts), ok


def _alpha_bound(all_metrics):
    sweep = all_metrics["alpha_sweep"]
    predicted, simulated = sweep["predicted_alpha_min"], sweep["simulated_alpha_min"]
    ratio = sweep["grid_ratio"]
    ok = simulated is not None and abs(math.log(simulated / predicted)) <= math.log(ratio) + 1e-9
    text = (f"predicted {_fmt(predicted)} s (sampled 2x2 loop, fuzzy linearised at the origin); "
            f"simulated {_fmt(simulated)} s with steps of {sweep['small_amplitude']:g} on a grid of "
            f"ratio {ratio:g}; with steps of {sweep['large_amplitude']:g} the loop settles only "
            f"from {_fmt(sweep.get('simulated_alpha_min_large_signal'))} s")
    return text, ok


CLAIMS = [
    Claim("Fig. 4", "IDOB-FUZZY converges faster than FUZZY (smaller IAE) on y1 and y2",
          _compare("IAE", lambda a, b: a < b, "step_output_disturbance"),
          "the Idob answers an output step through the high-frequency gain of F_y = q/g_n "
          "and, with the strong coupling g21, the two Idob loops ring before they settle; "
          "FUZZY, tuned on the nominal plant, rejects the step smoothly"),
    Claim("Fig. 4", "IDOB-FUZZY has a shorter settling time than FUZZY on y1 and y2",
          _compare("settling_time", lambda a, b: _settle(a) < _settle(b),
                   "step_output_disturbance"),
          "the same ringing keeps the outputs outside the 5 % band longer"),
    Claim("Fig. 4", "IDOB-FUZZY has smaller adjusting magnitudes (peak deviation) on y1 and y2",
          _compare("peak_deviation", lambda a, b: a < b, "step_output_disturbance"),
          "the step itself sets the first peak for every scheme, and the Idob's correction "
          "overshoots through the coupling"),
    Claim("Fig. 4 (b)", "the Idob's estimate coincides with the actual disturbance",
          _fig4_estimation,
          "an output disturbance has no exact input equivalent; the estimate approaches "
          "its steady-state value G(0)^-1 d_out only slowly"),
    Claim("Sec. IV", "a smaller alpha speeds up rejection but gives a larger, jittery response",
          _alpha_speed,
          "with the strong coupling the smaller alpha rings longer, so its IAE is not smaller "
          "on both outputs"),
    Claim("Sec. IV", "too small an alpha makes the loop sensitive to noise and destroys stability",
          _alpha_noise, "the measured loop did not behave as stated"),
    Claim("DESIGN 9", "the stability bound on alpha predicted by analysis agrees with "
          "co-simulation (within one grid step)", _alpha_bound,
          "the prediction and the simulated boundary differ by more than one grid step"),
    Claim("Fig. 6", "the Idob estimates the sinusoidal disturbances very well "
          "(RMS error below 10 % of the amplitude)", _fig6_estimation,
          "d_hat estimates everything that makes y differ from the nominal model: besides "
          "d_in it carries the cross-coupling (g21 u1 in loop 2, g12 u2 in loop 1) and the "
          "model error, so it does not coincide with d_in"),
    Claim("Fig. 6", "IDOB-FUZZY has much smaller fluctuation amplitudes on y1 and y2 (peak)",
          _compare("peak_deviation", lambda a, b: a < 0.5 * b, "sinusoidal_input_disturbance"),
          "the reduction is less than half"),
    Claim("Fig. 6", "the fluctuation frequencies are almost the same under both schemes",
          _fig6_frequency, "the dominant frequencies differ by more than 10 %"),
    Claim("Fig. 6", "IDOB-FUZZY rejects the sinusoidal disturbances better (smaller IAE) on y1 "
          "and y2", _compare("IAE", lambda a, b: a < b, "sinusoidal_input_disturbance"),
          "the measured IAE is not smaller on both outputs"),
    Claim("Remark 3", "with the Idobs the real plant tracks set points like the nominal plant",
          _remark3,
          "the Idobs also cancel the cross-coupling, which the nominal plant has: the real "
          "plant with the Idobs behaves like the nominal plant with the Idobs (decoupled "
          "nominal diagonal), not like the nominal plant without them"),
    Claim("Remark 4", "high-frequency measurement noise is filtered out of the outputs "
          "(std(y) below half of std(n))", _remark4,
          "noise passes into the outputs"),
]


def fig6_iae_statement(all_metrics: dict) -> str:
    """The sentence on the Fig. 6 IAE, with the measured ratios."""
    s = all_metrics["sinusoidal_input_disturbance"]
    case = "idob_fuzzy_alpha15"
    ratios = [_m(s, case, o, "IAE") / _m(s, "fuzzy", o, "IAE") for o in ("y1", "y2")]
    verb = "reduces" if all(r < 1 for r in ratios) else "does not reduce"
    return (f"In the Fig. 6 case IDOB-FUZZY ({s['cases'][case]['label']}) {verb} the IAE on both "
            f"outputs against FUZZY: IAE(IDOB-FUZZY)/IAE(FUZZY) = {ratios[0]:.2f} on y1 and "
            f"{ratios[1]:.2f} on y2.")


def _metric_table(scenario: dict) -> list[str]:
    keys = ["IAE", "ISE", "peak_deviation", "settling_time", "total_variation_u"]
    if any("rms_d_hat_minus_d_in" in c["metrics"]["y1"]
           for c in scenario["cases"].values() if c.get("metrics")):
        keys.append("rms_d_hat_minus_d_in")
    lines = ["| scheme | output | " + " | ".join(keys) + " |",
             "|---|---|" + "---|" * len(keys)]
    for case, entry in scenario["cases"].items():
        if not entry.get("metrics"):
            lines.append(f"| {entry['label']} | - | failed: "
                         f"{(entry['error'] or '').splitlines()[0]} |")
            continue
        for out in ("y1", "y2"):
            values = [_fmt(entry["metrics"][out].get(k)) for k in keys]
            lines.append(f"| {entry['label']} | {out} | " + " | ".join(values) + " |")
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


def write_report(results: Path, scenarios: list[str]) -> Path:
    """Write ``results/REPORT.md`` from the scenarios' metrics and figures."""
    results = Path(results)
    all_metrics = {name: m for name in list(scenarios) + ["alpha_sweep", "monte_carlo"]
                   if (m := _load(results, name))}
    lines = ["# IDOB-FUZZY reproduction report", "",
             "Generated by `python -m scenarios.run_all` from the runs in this folder "
             "(FMPy master, Gauss-Seidel, on the FMUs). Deviation variables; the paper's "
             "section IV is the reference. Settling time: 5 % band of the peak deviation "
             "after the event; \"not settled\" if still outside in the last 5 % of the run.",
             ""]
    if "sinusoidal_input_disturbance" in all_metrics:
        lines += ["## Headline", "", fig6_iae_statement(all_metrics), ""]
    lines += ["## The paper's claims against our measurements", "",
              "| source | claim | measured | verdict |", "|---|---|---|---|"]
    for claim in CLAIMS:
        try:
            measured, holds = claim.check(all_metrics)
        except (KeyError, TypeError) as missing:   # a scenario or a metric was not run
            measured, holds = f"not measured ({type(missing).__name__}: {missing})", None
        verdict = "holds" if holds else ("not measured" if holds is None
                                         else f"does not hold, because {claim.reason}")
        cells = [claim.source, claim.text, measured, verdict]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines.append("")
    lines += _analysis_section(all_metrics)
    for name, scenario in all_metrics.items():
        if name in ("alpha_sweep", "monte_carlo"):
            continue
        lines += [f"## {scenario['title']}", "", f"`results/{name}/`, {scenario['stop_time']:g} s "
                  f"at H = {scenario['step_size']:g} s.", ""]
        lines += _metric_table(scenario) + [""]
        for figure in scenario.get("figures", []):
            lines.append(f"![{figure}]({name}/{figure})")
        lines.append("")
    path = results / "REPORT.md"
    path.write_text("\n".join(lines))
    return path
