"""The paper's claims (section IV), checked under each outer loop on our measurements.

A :class:`Claim` has a check on the results by scenario (typed records,
:class:`~scenarios.results_view.ScenarioResults`): it returns what was
measured and whether the claim holds. Every claim is checked twice, for
IDOB-FUZZY against FUZZY and for IDOB-MPC against MPC
(:data:`scenarios.schemes.SCHEMES`), with the reason we found, per outer
loop, when it does not hold. :func:`verdicts` evaluates them all: a claim
whose results were not run says so; one whose case is missing or failed is
an error that names the case, never "not measured".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Callable

from .claim_reasons import REASONS
from .measurement_noise import UNSTABLE_ALPHA
from ..results_view import ScenarioResults, format_value
from ..schemes import SCHEMES, Scheme
from .setpoint_tracking import REMARK3_CASES

__all__ = ["Claim", "CLAIMS", "verdicts"]

#: the outer loops every claim is checked under
CLAIM_SCHEMES = ("fuzzy", "mpc")


@dataclass(frozen=True)
class Claim:
    """A claim of the paper and how we check it under one outer loop.

    ``check(metrics by scenario) -> (measured text, holds)``; ``reason`` says
    why it does not hold in our reproduction; ``scheme`` is the outer loop.
    """

    source: str
    text: str
    check: Callable[[dict], tuple[str, bool]]
    reason: str
    #: the results the check reads (scenario folders, "alpha_sweep", "monte_carlo")
    needs: tuple[str, ...] = ()
    scheme: str = "fuzzy"


def _settle(value) -> float:
    return math.inf if value is None else value


def _idob_cases(scenario: ScenarioResults, scheme: Scheme) -> list[str]:
    # the deliberately unstable case of the noise scenario is judged on its own
    return [k for k in scheme.idob_keys(scenario.cases)
            if not k.endswith(f"_alpha{UNSTABLE_ALPHA:g}")]


def _compare(metric: str, better: Callable, scenario_name: str, all_metrics, scheme: Scheme):
    s = all_metrics[scenario_name]
    parts, ok = [], True
    for case in _idob_cases(s, scheme):
        for out in ("y1", "y2"):
            mine, base = s.metric(case, out, metric), s.metric(scheme.key, out, metric)
            holds = better(mine, base)
            ok &= holds
            parts.append(f"{out} {s.case(case).label}: {format_value(mine)} vs "
                         f"{scheme.baseline_label} {format_value(base)}")
    return "; ".join(parts), ok


def _fig4_estimation(all_metrics, scheme: Scheme):
    s = all_metrics["step_output_disturbance"]
    parts, ok = [], True
    for case in _idob_cases(s, scheme):
        err = s.extra_of(case)
        for i in (1, 2):
            rel = err[f"d_hat{i}_final_relative_error"]
            ok &= rel < 0.05
            parts.append(f"d_hat{i} {s.case(case).label}: final error "
                         f"{100 * rel:.1f} % of G(0)^-1 d_out")
    return "; ".join(parts), ok


def _alpha_speed(all_metrics, scheme: Scheme):
    s = all_metrics["step_output_disturbance"]
    small, large = scheme.idob_key(15), scheme.idob_key(40)
    faster = all(s.metric(small, o, "IAE") < s.metric(large, o, "IAE") for o in ("y1", "y2"))
    rougher = all(s.metric(small, o, "total_variation_u") > s.metric(large, o, "total_variation_u")
                  for o in ("y1", "y2"))
    text = "; ".join(
        f"{o}: IAE {format_value(s.metric(small, o, 'IAE'))} (alpha 15) vs "
        f"{format_value(s.metric(large, o, 'IAE'))} "
        f"(alpha 40), TV(u) {format_value(s.metric(small, o, 'total_variation_u'))} vs "
        f"{format_value(s.metric(large, o, 'total_variation_u'))}" for o in ("y1", "y2"))
    return text, faster and rougher


def _alpha_noise(all_metrics, scheme: Scheme):
    s = all_metrics["measurement_noise"].extra
    small, large = s[scheme.idob_key(15)], s[scheme.idob_key(40)]
    noisier = all(small[f"u{i}_total_variation_noise_only"] >
                  large[f"u{i}_total_variation_noise_only"] for i in (1, 2))
    unstable = s[scheme.idob_key(UNSTABLE_ALPHA)]
    diverged = unstable["diverged"]
    text = (f"TV(u1) over the noise-only stretch {format_value(small['u1_total_variation_noise_only'])} "
            f"(alpha 15) vs {format_value(large['u1_total_variation_noise_only'])} (alpha 40); "
            f"TV(u2) {format_value(small['u2_total_variation_noise_only'])} vs "
            f"{format_value(large['u2_total_variation_noise_only'])}; alpha = {UNSTABLE_ALPHA:g} diverged: "
            f"{format_value(diverged)} (max |y| {format_value(unstable['max_abs_y'])})")
    return text, noisier and diverged


def _alpha_bound(all_metrics, scheme: Scheme):
    sweep = all_metrics["alpha_sweep"]
    loop = sweep[scheme.key]
    predicted, simulated = loop["predicted_alpha_min"], loop["simulated_alpha_min"]
    ratio = sweep["grid_ratio"]
    large = loop.get("simulated_alpha_min_large_signal")

    def agrees(simulated):
        return simulated is not None and abs(math.log(simulated / predicted)) <= math.log(ratio) + 1e-9
    # the fuzzy PI is amplitude dependent: its small-signal bound is the one predicted; the
    # unconstrained MPC loop is linear, so the bound must hold for both step sizes
    ok = agrees(simulated) and (scheme.key == "fuzzy" or agrees(large))
    how = ("the fuzzy PI linearised at the origin" if scheme.key == "fuzzy"
           else "exact: the unconstrained MPC is linear")
    text = (f"predicted {format_value(predicted)} s (sampled 2x2 loop, {how}); "
            f"simulated {format_value(simulated)} s with steps of {sweep['small_amplitude']:g} on a "
            f"grid of ratio {ratio:g}; with steps of {sweep['large_amplitude']:g} the loop settles "
            f"only from {format_value(large)} s")
    return text, ok


def _fig6_estimation(all_metrics, scheme: Scheme):
    s = all_metrics["sinusoidal_input_disturbance"]
    parts, ok = [], True
    for case in _idob_cases(s, scheme):
        for out, i in (("y1", 1), ("y2", 2)):
            rms = s.metric(case, out, "rms_d_hat_minus_d_in")
            ok &= rms < 0.1 * 0.1
            parts.append(f"RMS(d_hat{i} - d_in{i}) {s.case(case).label}: {format_value(rms)} "
                         f"({100 * rms / 0.1:.0f} % of the amplitude 0.1)")
    return "; ".join(parts), ok


def _fig6_frequency(all_metrics, scheme: Scheme):
    s = all_metrics["sinusoidal_input_disturbance"]
    base = s.extra_of(scheme.key)
    parts, ok = [], True
    for case in _idob_cases(s, scheme):
        values = s.extra_of(case)
        for i in (1, 2):
            w, w0 = values[f"y{i}_dominant_frequency_rad_s"], base[f"y{i}_dominant_frequency_rad_s"]
            ok &= abs(w - w0) <= 0.1 * w0
            parts.append(f"y{i} {case}: {format_value(w)} rad/s vs {scheme.baseline_label} "
                         f"{format_value(w0)} rad/s")
    return "; ".join(parts), ok


def _remark3(all_metrics, scheme: Scheme):
    s = all_metrics["setpoint_tracking"]
    real_with, real_without, nominal_without, nominal_with = REMARK3_CASES[scheme.key]
    idob, plain = s.extra_of(real_with), s.extra_of(real_without)
    far = f"max_distance_from_{nominal_without}"
    ok = all(idob[f"y{i}_{far}"] < plain[f"y{i}_{far}"] for i in (1, 2))
    text = "; ".join(
        f"max |y{i} - y{i} nominal| {format_value(idob[f'y{i}_{far}'])} with the Idobs "
        f"({s.case(real_with).label}) vs {format_value(plain[f'y{i}_{far}'])} without; from the "
        f"nominal plant with the Idobs "
        f"{format_value(idob.get(f'y{i}_max_distance_from_{nominal_with}'))}" for i in (1, 2))
    return text, ok


def _remark4(all_metrics, scheme: Scheme):
    s = all_metrics["measurement_noise"].extra
    parts, ok = [], True

    def ratio(case, i):
        return s[case][f"y{i}_std_noise_only"] / s[case][f"n{i}_std_noise_only"]
    for case in (scheme.idob_key(15), scheme.idob_key(40)):
        for i in (1, 2):
            ok &= ratio(case, i) < 0.5
            parts.append(f"std(y{i}) / std(n{i}) {case}: {ratio(case, i):.2f}")
    parts.append(f"{scheme.baseline_label} alone: " + ", ".join(
        f"{ratio(scheme.key, i):.2f} (y{i})" for i in (1, 2)))
    return "; ".join(parts), ok


#: (id, source, text template, check, needs); the template's {idob} and {base} are the
#: scheme's labels, {under} is "" for IDOB-FUZZY (the paper's wording) and " (IDOB-MPC)" else,
#: {bound_steps} says that the linear MPC loop's bound must hold for both step sizes
_TABLE = [
    ("fig4_iae", "Fig. 4", "{idob} converges faster than {base} (smaller IAE) on y1 and y2",
     partial(_compare, "IAE", lambda a, b: a < b, "step_output_disturbance"),
     "step_output_disturbance"),
    ("fig4_settling", "Fig. 4", "{idob} has a shorter settling time than {base} on y1 and y2",
     partial(_compare, "settling_time", lambda a, b: _settle(a) < _settle(b),
             "step_output_disturbance"), "step_output_disturbance"),
    ("fig4_peak", "Fig. 4", "{idob} has smaller adjusting magnitudes (peak deviation) on y1 and y2",
     partial(_compare, "peak_deviation", lambda a, b: a < b, "step_output_disturbance"),
     "step_output_disturbance"),
    ("fig4_estimation", "Fig. 4 (b)", "the Idob's estimate coincides with the actual "
     "disturbance{under}", _fig4_estimation, "step_output_disturbance"),
    ("alpha_speed", "Sec. IV", "a smaller alpha speeds up rejection but gives a larger, jittery "
     "response{under}", _alpha_speed, "step_output_disturbance"),
    ("alpha_noise", "Sec. IV", "too small an alpha makes the loop sensitive to noise and destroys "
     "stability{under}", _alpha_noise, "measurement_noise"),
    ("alpha_bound", "DESIGN 9", "the stability bound on alpha predicted by analysis agrees with "
     "co-simulation (within one grid step){bound_steps}{under}", _alpha_bound, "alpha_sweep"),
    ("fig6_estimation", "Fig. 6", "the Idob estimates the sinusoidal disturbances very well "
     "(RMS error below 10 % of the amplitude){under}", _fig6_estimation,
     "sinusoidal_input_disturbance"),
    ("fig6_peak", "Fig. 6", "{idob} has much smaller fluctuation amplitudes on y1 and y2 (peak)",
     partial(_compare, "peak_deviation", lambda a, b: a < 0.5 * b, "sinusoidal_input_disturbance"),
     "sinusoidal_input_disturbance"),
    ("fig6_frequency", "Fig. 6", "the fluctuation frequencies are almost the same under both "
     "schemes{under}", _fig6_frequency, "sinusoidal_input_disturbance"),
    ("fig6_iae", "Fig. 6", "{idob} rejects the sinusoidal disturbances better (smaller IAE) on y1 "
     "and y2", partial(_compare, "IAE", lambda a, b: a < b, "sinusoidal_input_disturbance"),
     "sinusoidal_input_disturbance"),
    ("remark3", "Remark 3", "with the Idobs the real plant tracks set points like the nominal "
     "plant{under}", _remark3, "setpoint_tracking"),
    ("remark4", "Remark 4", "high-frequency measurement noise is filtered out of the outputs "
     "(std(y) below half of std(n)){under}", _remark4, "measurement_noise"),
]


def _claims(scheme: Scheme) -> list[Claim]:
    under = "" if scheme.key == "fuzzy" else f" ({scheme.label})"
    bound_steps = "" if scheme.key == "fuzzy" else " for small and large steps alike"
    return [Claim(source, text.format(idob=scheme.label, base=scheme.baseline_label, under=under,
                                      bound_steps=bound_steps),
                  partial(check, scheme=scheme), REASONS[scheme.key][key], (needs,), scheme.key)
            for key, source, text, check, needs in _TABLE]


#: every claim under IDOB-FUZZY, then under IDOB-MPC
CLAIMS = [claim for name in CLAIM_SCHEMES for claim in _claims(SCHEMES[name])]


def verdicts(all_metrics: dict) -> list[tuple[Claim, str, bool | None]]:
    """``(claim, measured, holds)`` of every claim; ``holds`` is None if not run.

    A check that needs a case that is missing or failed does not hide it:
    its ``measured`` text is "error: ..." naming the case, and ``holds`` False.
    """
    out = []
    for claim in CLAIMS:
        absent = [n for n in claim.needs if n not in all_metrics]
        if absent:
            out.append((claim, f"not run in this report: {', '.join(absent)}", None))
            continue
        try:
            measured, holds = claim.check(all_metrics)
        except (KeyError, TypeError) as error:
            out.append((claim, f"error: {error}", False))
            continue
        out.append((claim, measured, bool(holds)))
    return out
