"""Performance metrics of a run (DESIGN section 9).

All take the sampled signal at the communication points; integrals use the
trapezoidal rule on that grid.

- IAE ``int |e| dt`` and ISE ``int e^2 dt``;
- peak deviation ``max |e|``;
- settling time: from an event time to the last time ``|e|`` leaves a band
  of ``band_fraction`` times the peak deviation; ``None`` if the signal is
  still outside the band in the last ``tail_fraction`` of the run (it has
  not settled, e.g. under a persistent sinusoidal disturbance);
- total variation of ``u``: ``sum |u_{k+1} - u_k|``;
- RMS of the estimation error ``d_hat - d_in`` after a transient.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["iae", "ise", "peak_deviation", "settling_time", "total_variation",
           "rms_after"]


def _arrays(t, e):
    t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"time and signal must be 1-D of one length, got {t.shape}, {e.shape}")
    return t, e


def iae(t, e) -> float:
    """Integral of the absolute error."""
    t, e = _arrays(t, e)
    return float(np.trapezoid(np.abs(e), t))


def ise(t, e) -> float:
    """Integral of the squared error."""
    t, e = _arrays(t, e)
    return float(np.trapezoid(e * e, t))


def peak_deviation(e) -> float:
    """Largest absolute deviation."""
    return float(np.max(np.abs(np.asarray(e, dtype=float))))


def settling_time(t, e, t_event: float = 0.0, band_fraction: float = 0.05,
                  tail_fraction: float = 0.05) -> float | None:
    """Time from ``t_event`` until ``|e|`` stays within the band for good.

    Parameters
    ----------
    t, e : array_like
        Time and deviation.
    t_event : float
        When the disturbance or set-point change acts.
    band_fraction : float
        Band half-width as a fraction of the peak deviation after ``t_event``.
    tail_fraction : float
        If the last exit from the band lies in this final fraction of the
        run, the signal has not settled and ``None`` is returned.
    """
    t, e = _arrays(t, e)
    after = t >= t_event
    if not np.any(after):
        raise ValueError(f"t_event {t_event} is after the end of the run {t[-1]}")
    t, e = t[after], np.abs(e[after])
    peak = float(e.max())
    if peak == 0.0:
        return 0.0
    outside = np.flatnonzero(e > band_fraction * peak)
    last = t[outside[-1]] if outside.size else t[0]
    if last >= t[-1] - tail_fraction * (t[-1] - t[0]):
        return None
    return float(last - t_event)


def total_variation(u) -> float:
    """``sum |u_{k+1} - u_k|``: how much the manipulated variable moves."""
    return float(np.sum(np.abs(np.diff(np.asarray(u, dtype=float)))))


def rms_after(t, x, t_from: float) -> float:
    """Root mean square of ``x`` over ``t >= t_from``."""
    t, x = _arrays(t, x)
    tail = x[t >= t_from]
    if tail.size == 0:
        raise ValueError(f"no samples after t = {t_from}")
    return float(math.sqrt(np.mean(tail * tail)))
