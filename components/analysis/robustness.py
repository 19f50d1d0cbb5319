"""SISO robust stability of one Idob loop: ``||q Delta||_inf < 1``.

The real element is ``g = g_n (1 + Delta)``; ``Delta`` comes from a list of
plants (``Delta = g/g_n - 1``, the largest magnitude at each frequency) or
from a weight ``|Delta(jw)| <= |W(jw)|``. The Idob loop with the real
element is ``y = (1 - q) d`` on the nominal model and stays stable for every
such ``Delta`` if ``max_w |q(jw) Delta(jw)| < 1`` (small gain). Because
``|q(jw)| = (1 + alpha^2 w^2)^(-order/2)`` (the delay and all-pass have unit
magnitude), the norm falls as alpha grows, so the smallest admissible alpha
is found by bisection.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..runtime.idob_design import design_for
from ..runtime.plant import ElementParameters, RationalElement, element_transfer_function
from .bisection import boundary

#: a nominal or real element in either form (components.runtime.plant)
Element = ElementParameters | RationalElement

__all__ = ["FREQUENCIES", "uncertainty_magnitude", "q_magnitude", "robust_norm",
           "robust_margin", "robust_alpha_min"]

#: frequency grid (rad/s) of the sweeps: fine enough for delays of ~10 s
FREQUENCIES = np.logspace(-4, 2, 20001)


def _response(p: Element, w: np.ndarray) -> np.ndarray:
    num, den, delay = element_transfer_function(p)
    s = 1j * w
    return np.polyval(num, s) / np.polyval(den, s) * np.exp(-delay * s)


def uncertainty_magnitude(nominal: Element,
                          plants: Sequence[Element] | None = None,
                          weight: Callable[[np.ndarray], np.ndarray] | None = None,
                          w: np.ndarray = FREQUENCIES) -> np.ndarray:
    """``max over plants |g/g_n - 1|`` (or ``|weight(jw)|``) on the grid ``w``.

    Raises
    ------
    ValueError
        Unless exactly one of ``plants`` and ``weight`` is given.
    """
    if (plants is None) == (weight is None):
        raise ValueError("give either plants (a list of real elements) or a weight")
    if weight is not None:
        return np.abs(np.asarray(weight(1j * w)))
    g_n = _response(nominal, w)
    return np.max([np.abs(_response(p, w) / g_n - 1.0) for p in plants], axis=0)


def q_magnitude(alpha: float, order: int, w: np.ndarray = FREQUENCIES) -> np.ndarray:
    """``|q(jw)| = (1 + alpha^2 w^2)^(-order/2)``."""
    return (1.0 + (alpha * w) ** 2) ** (-order / 2.0)


def _order(nominal: Element, order: int | None) -> int:
    return design_for(nominal, 1.0, order).order


def robust_norm(nominal: Element, alpha: float, order: int | None = None,
                plants=None, weight=None, w: np.ndarray = FREQUENCIES) -> float:
    """``max_w |q(jw) Delta(jw)|`` at ``alpha``."""
    delta = uncertainty_magnitude(nominal, plants, weight, w)
    return float(np.max(q_magnitude(alpha, _order(nominal, order), w) * delta))


def robust_margin(nominal: Element, alpha: float, order: int | None = None,
                  plants=None, weight=None) -> float:
    """``1 - ||q Delta||_inf``: positive means robustly stable, with that much to spare."""
    return 1.0 - robust_norm(nominal, alpha, order, plants, weight)


def robust_alpha_min(nominal: Element, order: int | None = None, plants=None,
                     weight=None, w: np.ndarray = FREQUENCIES,
                     bracket=(1e-3, 1e4), bound: float = 1.0) -> float:
    """Smallest alpha with ``||q Delta||_inf < bound`` (to a relative 1e-6).

    ``bound = 1`` is robust stability; ``bound = 1 - margin`` asks for a
    margin. Returns 0.0 if even the smallest alpha of ``bracket`` satisfies it.

    Raises
    ------
    ValueError
        If ``|Delta| >= 1`` at zero frequency (no alpha helps: ``q(0) = 1``)
        or no alpha in ``bracket`` suffices.
    """
    n = _order(nominal, order)
    delta = uncertainty_magnitude(nominal, plants, weight, w)
    if delta[0] >= bound:
        raise ValueError(f"|Delta| = {delta[0]:.3g} >= {bound:g} at low frequency: no "
                         f"filter q with q(0) = 1 brings ||q Delta|| below {bound:g}")

    def norm(alpha):
        return float(np.max(q_magnitude(alpha, n, w) * delta))

    lo, hi = bracket
    if norm(lo) < bound:
        return 0.0
    if norm(hi) >= bound:
        raise ValueError(f"no alpha up to {hi} makes ||q Delta||_inf < {bound:g}")
    return boundary(lambda alpha: norm(alpha) >= bound, lo, hi, 1e-6)
