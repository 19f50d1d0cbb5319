"""A low-order delayed model of one element fitted to its step response (issue 17).

Three structures of section 5's form ``K (zero s + 1) e^{-delay s} / ((T1 s + 1)(T2 s + 1))``,
each fitted by ``scipy.optimize.least_squares`` with the delay a fitted parameter:

- ``FOPDT``: ``zero = T2 = 0``;
- ``SOPDT``: ``zero = 0``;
- ``SOPDT+zero``: all five (``zero < 0`` is a right-half-plane zero: an inverse response).

Their unit-step responses are analytic (:func:`step_model`). Each fit starts from the
data: the gain from the final value, the delay from the first move beyond 2 % of it, the
time constant from the 63 % point, and the two-lag structures from a few spreads of the
lags and, with a zero, from an inverse, a flat and an overshooting start; the best of the
starts is kept. The rule that picks the structure (:func:`fit_element`): the smallest
one whose RMS error is within :data:`RMS_TOLERANCE` of the best structure's RMS error, or
within :data:`ABSOLUTE_TOLERANCE` of the step's final value. Numpy; scipy imported where
the fit runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .runtime.plant import ElementParameters

__all__ = ["STRUCTURES", "Fit", "step_model", "fit_structure", "fit_element",
           "RMS_TOLERANCE", "ABSOLUTE_TOLERANCE"]

#: the structures tried, smallest first, and their free parameters
STRUCTURES = {"FOPDT": ("K", "T1", "delay"), "SOPDT": ("K", "T1", "T2", "delay"),
              "SOPDT+zero": ("K", "zero", "T1", "T2", "delay")}
#: a larger structure is chosen only if it cuts the smallest adequate RMS error by more
RMS_TOLERANCE = 0.10
#: an RMS error below this fraction of the final value is adequate whatever the best is
ABSOLUTE_TOLERANCE = 1e-4


@dataclass(frozen=True)
class Fit:
    """A fitted element: its structure, parameters and step-response errors."""

    structure: str
    parameters: ElementParameters
    rms: float            # RMS error of the step response (output units)
    max_error: float      # largest error of the step response
    final: float          # the step's final value in the data (output units)
    converged: bool       # least_squares met a tolerance (not its evaluation limit)


def step_model(p: ElementParameters, t: np.ndarray) -> np.ndarray:
    """Response of ``p`` to a unit step at ``t = 0``, analytic (zero before the delay).

    The fit needs it at any sample times, so it is written out here rather than taken
    from :func:`components.runtime.mpc_design.step_response` (exact, at multiples of a
    sample time); tests/test_identification.py checks the two agree.

    Parameters
    ----------
    p : ElementParameters
        The element (a lag of 0 drops its factor; without lags it must have no zero).
    t : array_like
        Times in s after the step.

    Returns
    -------
    ndarray
        The response at ``t``.

    Raises
    ------
    ValueError
        For a zero without a lag (an improper element: its step response has an impulse).
    """
    tau = np.maximum(np.asarray(t, dtype=float) - p.delay, 0.0)
    T1, T2, z = max(p.T1, p.T2), min(p.T1, p.T2), p.zero
    if T1 == 0.0:                        # a gain and a delay
        if z != 0.0:
            raise ValueError(f"zero = {z} without a lag is improper (an impulse in the step "
                             f"response)")
        shape = np.where(tau > 0.0, 1.0, 0.0)
    elif T2 == 0.0:
        shape = 1.0 - (1.0 - z / T1) * np.exp(-tau / T1)
        shape = np.where(tau > 0.0, shape, 0.0)
    elif T1 - T2 <= 1e-6 * T1:          # repeated lag: the limit of the formula below
        T = 0.5 * (T1 + T2)
        shape = 1.0 - (1.0 + (T - z) * tau / (T * T)) * np.exp(-tau / T)
    else:
        shape = 1.0 - ((T1 - z) * np.exp(-tau / T1) - (T2 - z) * np.exp(-tau / T2)) / (T1 - T2)
    return p.K * shape


def _parameters(structure: str, theta) -> ElementParameters:
    """The element of a parameter vector, its lags in order (``T1 >= T2``: the model is
    symmetric in them)."""
    values = dict(zip(STRUCTURES[structure], (float(v) for v in theta)))
    T1, T2 = values["T1"], values.get("T2", 0.0)
    return ElementParameters(values["K"], values.get("zero", 0.0), max(T1, T2), min(T1, T2),
                             values["delay"])


def _final(y: np.ndarray) -> float:
    """The step's final value: the mean of the last tenth of the record."""
    return float(np.mean(y[-max(1, len(y) // 10):]))


def _starts(structure: str, t: np.ndarray, y: np.ndarray):
    """Initial parameter vectors from the data (the module docstring)."""
    final = _final(y)
    moved = np.flatnonzero(np.abs(y) > 0.02 * abs(final))
    delay = float(t[moved[0]]) if moved.size else 0.0
    reached = np.flatnonzero((y - 0.63 * final) * np.sign(final) >= 0.0)
    T = max(float(t[reached[0]]) - delay if reached.size else (t[-1] - delay) / 3.0,
            (t[1] - t[0]) if len(t) > 1 else 1.0)
    if structure == "FOPDT":
        return [(final, T, delay)]
    splits = ((0.5, 0.5), (0.8, 0.2), (0.95, 0.05))
    lags = [(T * a, T * b) for a, b in splits]
    if structure == "SOPDT":
        return [(final, a, b, max(0.0, delay - b)) for a, b in lags]
    return [(final, z * T, a, b, max(0.0, delay - b)) for a, b in lags for z in (-1.0, 0.0, 2.0)]


def fit_structure(structure: str, t, y) -> Fit:
    """The best fit of one structure to a unit-step response, over the starts of the data.

    Parameters
    ----------
    structure : str
        A key of :data:`STRUCTURES`.
    t, y : array_like
        Times after the step (s) and the response per unit step.

    Returns
    -------
    Fit
        The lags are bounded below by ``1e-6`` of the record (so a zero never stands
        without a lag).
    """
    from scipy.optimize import least_squares
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    names = STRUCTURES[structure]
    span = max(float(t[-1]), 1e-9)
    low = [-np.inf if n in ("K", "zero") else 1e-6 * span if n in ("T1", "T2") else 0.0
           for n in names]
    high = [np.inf if n != "delay" else span for n in names]
    best = None
    for start in _starts(structure, t, y):
        x0 = np.clip(np.array(start, dtype=float), low, high)
        result = least_squares(lambda theta: step_model(_parameters(structure, theta), t) - y,
                               x0, bounds=(low, high), x_scale="jac", method="trf",
                               max_nfev=400 * len(names))
        if best is None or result.cost < best.cost:
            best = result
    p = _parameters(structure, best.x)
    error = step_model(p, t) - y
    final = _final(y)
    return Fit(structure, p, float(math.sqrt(np.mean(error ** 2))), float(np.max(np.abs(error))),
               final, bool(best.status > 0))


def fit_element(t, y) -> tuple[Fit, dict[str, Fit]]:
    """Every structure fitted to the unit-step response ``y(t)``, and the one chosen.

    The chosen one is the smallest structure whose RMS error is at most
    ``(1 + RMS_TOLERANCE)`` times the best RMS error of all, or at most
    ``ABSOLUTE_TOLERANCE`` times the final value.

    Parameters
    ----------
    t, y : array_like
        Times after the step (s) and the response per unit step.

    Raises
    ------
    ValueError
        If the chosen structure's fit did not converge.

    Returns
    -------
    chosen : Fit
    fits : dict of str to Fit
        Every structure's fit, by name.
    """
    fits = {name: fit_structure(name, t, y) for name in STRUCTURES}
    best = min(f.rms for f in fits.values())
    for name in STRUCTURES:
        fit = fits[name]
        if fit.rms <= (1.0 + RMS_TOLERANCE) * best or fit.rms <= ABSOLUTE_TOLERANCE * abs(fit.final):
            if not fit.converged:
                raise ValueError(f"the {name} fit did not converge (least_squares stopped at "
                                 f"its evaluation limit); the data may not be a step response")
            return fit, fits
    raise AssertionError("unreachable: the best structure is within its own tolerance")
