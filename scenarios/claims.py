"""The paper's claims (section IV) and how each is checked on our measurements.

A :class:`Claim` has a check on the results by scenario (typed records,
:class:`ScenarioResults`): it returns what was measured and whether the
claim holds. A claim that does not hold carries the reason we found when we
analysed the runs. :func:`verdicts` evaluates them all: a claim whose
results were not run says so; one whose case is missing or failed is an
error that names the case, never "not measured".
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .measurement_noise import UNSTABLE_ALPHA
from .records import RunRecord

__all__ = ["Claim", "CLAIMS", "ScenarioResults", "load_results", "verdicts", "format_value"]


class _Named(dict):
    """A dict whose missing key is a KeyError naming where it was looked for."""

    def __init__(self, where: str, values):
        super().__init__(values)
        self.where = where

    def __missing__(self, key):
        raise KeyError(f"{self.where} has no entry {key!r} (it has {sorted(self)})")


@dataclass
class ScenarioResults:
    """One scenario's ``metrics.json``, typed."""

    name: str
    title: str
    stop_time: float
    step_size: float
    interrupted: object
    cases: dict[str, RunRecord]
    extra: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)
    errors: dict = field(default_factory=dict)

    def case(self, key: str) -> RunRecord:
        """The record of case ``key``; ``KeyError`` names the scenario and the case."""
        if key not in self.cases:
            raise KeyError(f"scenario {self.name} has no case {key!r} (it has "
                           f"{sorted(self.cases)})")
        return self.cases[key]

    def metric(self, key: str, output: str, metric: str):
        """``metric`` of ``output`` in case ``key`` (KeyError naming a failed case)."""
        return getattr(self.case(key).output(output), metric)

    def extra_of(self, key: str) -> dict:
        """The scenario's own metrics of case ``key``."""
        return self.extra[key]


def load_results(results: Path, name: str):
    """``results/<name>/metrics.json``: ScenarioResults for a scenario, a dict for the
    sweeps, None if it is absent; ``ValueError`` names a file it cannot read."""
    path = Path(results) / name / "metrics.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        if "cases" not in data:
            return data
        return ScenarioResults(
            data["scenario"], data["title"], data["stop_time"], data["step_size"],
            data.get("interrupted", False),
            {k: RunRecord.from_json(v) for k, v in data["cases"].items()},
            _Named(f"the scenario metrics of {name}",
                   {k: _Named(f"the scenario metrics of {name}/{k}", v)
                    for k, v in (data.get("scenario_metrics") or {}).items()}),
            data.get("figures", []), data.get("errors", {}))
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"cannot read {path}: {type(error).__name__}: {error}") from None


def format_value(value) -> str:
    """A metric as report text (None: "not settled")."""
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
    #: the results the check reads (scenario folders, "alpha_sweep", "monte_carlo")
    needs: tuple[str, ...] = ()


def _idob_cases(scenario: ScenarioResults) -> list[str]:
    # the deliberately unstable case of the noise scenario is judged on its own
    return [k for k, r in scenario.cases.items() if r.idob and r.metrics
            and not k.endswith(f"_alpha{UNSTABLE_ALPHA:g}")]


def _compare(metric: str, better: Callable, scenario_name: str):
    def check(all_metrics):
        s = all_metrics[scenario_name]
        parts, ok = [], True
        for case in _idob_cases(s):
            for out in ("y1", "y2"):
                mine, base = s.metric(case, out, metric), s.metric("fuzzy", out, metric)
                holds = better(mine, base)
                ok &= holds
                parts.append(f"{out} {s.case(case).label}: {format_value(mine)} vs FUZZY "
                             f"{format_value(base)}")
        return "; ".join(parts), ok
    return check


def _fig4_estimation(all_metrics):
    s = all_metrics["step_output_disturbance"]
    parts, ok = [], True
    for case in _idob_cases(s):
        err = s.extra_of(case)
        for i in (1, 2):
            rel = err[f"d_hat{i}_final_relative_error"]
            ok &= rel < 0.05
            parts.append(f"d_hat{i} {s.case(case).label}: final error "
                         f"{100 * rel:.1f} % of G(0)^-1 d_out")
    return "; ".join(parts), ok


def _alpha_speed(all_metrics):
    s = all_metrics["step_output_disturbance"]
    small, large = "idob_fuzzy_alpha15", "idob_fuzzy_alpha40"
    faster = all(s.metric(small, o, "IAE") < s.metric(large, o, "IAE") for o in ("y1", "y2"))
    rougher = all(s.metric(small, o, "total_variation_u") > s.metric(large, o, "total_variation_u")
                  for o in ("y1", "y2"))
    text = "; ".join(
        f"{o}: IAE {format_value(s.metric(small, o, 'IAE'))} (alpha 15) vs "
        f"{format_value(s.metric(large, o, 'IAE'))} "
        f"(alpha 40), TV(u) {format_value(s.metric(small, o, 'total_variation_u'))} vs "
        f"{format_value(s.metric(large, o, 'total_variation_u'))}" for o in ("y1", "y2"))
    return text, faster and rougher


def _alpha_noise(all_metrics):
    s = all_metrics["measurement_noise"].extra
    small, large = s["idob_fuzzy_alpha15"], s["idob_fuzzy_alpha40"]
    noisier = all(small[f"u{i}_total_variation_noise_only"] >
                  large[f"u{i}_total_variation_noise_only"] for i in (1, 2))
    unstable = s.get(f"idob_fuzzy_alpha{UNSTABLE_ALPHA:g}", {})
    diverged = unstable.get("diverged", False)
    text = (f"TV(u1) over the noise-only stretch {format_value(small['u1_total_variation_noise_only'])} "
            f"(alpha 15) vs {format_value(large['u1_total_variation_noise_only'])} (alpha 40); "
            f"TV(u2) {format_value(small['u2_total_variation_noise_only'])} vs "
            f"{format_value(large['u2_total_variation_noise_only'])}; alpha = {UNSTABLE_ALPHA:g} diverged: "
            f"{format_value(diverged)} (max |y| {format_value(unstable.get('max_abs_y'))})")
    return text, noisier and diverged


def _fig6_estimation(all_metrics):
    s = all_metrics["sinusoidal_input_disturbance"]
    parts, ok = [], True
    for case in _idob_cases(s):
        for out, i in (("y1", 1), ("y2", 2)):
            rms = s.metric(case, out, "rms_d_hat_minus_d_in")
            ok &= rms < 0.1 * 0.1
            parts.append(f"RMS(d_hat{i} - d_in{i}) {s.case(case).label}: {format_value(rms)} "
                         f"({100 * rms / 0.1:.0f} % of the amplitude 0.1)")
    return "; ".join(parts), ok


def _fig6_frequency(all_metrics):
    s = all_metrics["sinusoidal_input_disturbance"].extra
    base = s["fuzzy"]
    parts, ok = [], True
    for case, values in s.items():
        for i in (1, 2):
            w, w0 = values[f"y{i}_dominant_frequency_rad_s"], base[f"y{i}_dominant_frequency_rad_s"]
            ok &= abs(w - w0) <= 0.1 * w0
            if case != "fuzzy":
                parts.append(f"y{i} {case}: {format_value(w)} rad/s vs FUZZY {format_value(w0)} rad/s")
    return "; ".join(parts), ok


def _remark3(all_metrics):
    s = all_metrics["setpoint_tracking"].extra
    idob = s["real_idob_fuzzy"]
    plain = s["real_fuzzy"]
    ok = all(idob[f"y{i}_max_distance_from_nominal_fuzzy"] <
             plain[f"y{i}_max_distance_from_nominal_fuzzy"] for i in (1, 2))
    text = "; ".join(
        f"max |y{i} - y{i} nominal| {format_value(idob[f'y{i}_max_distance_from_nominal_fuzzy'])} with "
        f"the Idobs vs {format_value(plain[f'y{i}_max_distance_from_nominal_fuzzy'])} without; "
        f"from the nominal plant with the Idobs "
        f"{format_value(idob.get(f'y{i}_max_distance_from_nominal_idob_fuzzy'))}" for i in (1, 2))
    return text, ok


def _remark4(all_metrics):
    s = all_metrics["measurement_noise"].extra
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
    text = (f"predicted {format_value(predicted)} s (sampled 2x2 loop, fuzzy linearised at the origin); "
            f"simulated {format_value(simulated)} s with steps of {sweep['small_amplitude']:g} on a grid of "
            f"ratio {ratio:g}; with steps of {sweep['large_amplitude']:g} the loop settles only "
            f"from {format_value(sweep.get('simulated_alpha_min_large_signal'))} s")
    return text, ok


CLAIMS = [
    Claim("Fig. 4", "IDOB-FUZZY converges faster than FUZZY (smaller IAE) on y1 and y2",
          _compare("IAE", lambda a, b: a < b, "step_output_disturbance"),
          "the Idob answers an output step through the high-frequency gain of F_y = q/g_n "
          "and, with the strong coupling g21, the two Idob loops ring before they settle; "
          "FUZZY, tuned on the nominal plant, rejects the step smoothly",
          needs=('step_output_disturbance',)),
    Claim("Fig. 4", "IDOB-FUZZY has a shorter settling time than FUZZY on y1 and y2",
          _compare("settling_time", lambda a, b: _settle(a) < _settle(b),
                   "step_output_disturbance"),
          "the same ringing keeps the outputs outside the 5 % band longer",
          needs=('step_output_disturbance',)),
    Claim("Fig. 4", "IDOB-FUZZY has smaller adjusting magnitudes (peak deviation) on y1 and y2",
          _compare("peak_deviation", lambda a, b: a < b, "step_output_disturbance"),
          "the step itself sets the first peak for every scheme, and the Idob's correction "
          "overshoots through the coupling",
          needs=('step_output_disturbance',)),
    Claim("Fig. 4 (b)", "the Idob's estimate coincides with the actual disturbance",
          _fig4_estimation,
          "an output disturbance has no exact input equivalent; the estimate approaches "
          "its steady-state value G(0)^-1 d_out only slowly",
          needs=('step_output_disturbance',)),
    Claim("Sec. IV", "a smaller alpha speeds up rejection but gives a larger, jittery response",
          _alpha_speed,
          "with the strong coupling the smaller alpha rings longer, so its IAE is not smaller "
          "on both outputs",
          needs=('step_output_disturbance',)),
    Claim("Sec. IV", "too small an alpha makes the loop sensitive to noise and destroys stability",
          _alpha_noise, "the measured loop did not behave as stated",
          needs=('measurement_noise',)),
    Claim("DESIGN 9", "the stability bound on alpha predicted by analysis agrees with "
          "co-simulation (within one grid step)", _alpha_bound,
          "the prediction and the simulated boundary differ by more than one grid step",
          needs=('alpha_sweep',)),
    Claim("Fig. 6", "the Idob estimates the sinusoidal disturbances very well "
          "(RMS error below 10 % of the amplitude)", _fig6_estimation,
          "d_hat estimates everything that makes y differ from the nominal model: besides "
          "d_in it carries the cross-coupling (g21 u1 in loop 2, g12 u2 in loop 1) and the "
          "model error, so it does not coincide with d_in",
          needs=('sinusoidal_input_disturbance',)),
    Claim("Fig. 6", "IDOB-FUZZY has much smaller fluctuation amplitudes on y1 and y2 (peak)",
          _compare("peak_deviation", lambda a, b: a < 0.5 * b, "sinusoidal_input_disturbance"),
          "the reduction is less than half",
          needs=('sinusoidal_input_disturbance',)),
    Claim("Fig. 6", "the fluctuation frequencies are almost the same under both schemes",
          _fig6_frequency, "the dominant frequencies differ by more than 10 %",
          needs=('sinusoidal_input_disturbance',)),
    Claim("Fig. 6", "IDOB-FUZZY rejects the sinusoidal disturbances better (smaller IAE) on y1 "
          "and y2", _compare("IAE", lambda a, b: a < b, "sinusoidal_input_disturbance"),
          "the measured IAE is not smaller on both outputs",
          needs=('sinusoidal_input_disturbance',)),
    Claim("Remark 3", "with the Idobs the real plant tracks set points like the nominal plant",
          _remark3,
          "the Idobs also cancel the cross-coupling, which the nominal plant has: the real "
          "plant with the Idobs behaves like the nominal plant with the Idobs (decoupled "
          "nominal diagonal), not like the nominal plant without them",
          needs=('setpoint_tracking',)),
    Claim("Remark 4", "high-frequency measurement noise is filtered out of the outputs "
          "(std(y) below half of std(n))", _remark4,
          "noise passes into the outputs",
          needs=('measurement_noise',)),
]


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
