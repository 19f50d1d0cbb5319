"""IDOB design (pure): the filters of the paper's Eq. (1) for a nominal delayed model.

``q = e^{-delay s} A(s) / (alpha s + 1)^order`` with the all-pass
``A = (1 + zero s)/(1 - zero s)`` for a right-half-plane zero (zero < 0),
``F_y = q/g_n`` and ``F_u = q`` (DESIGN section 5); the runtime is
:mod:`components.runtime.idob`. Standard library and numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .lti import strip_leading_zeros

__all__ = ["IdobDesign", "design_idob", "relative_degree", "DEFAULT_ALPHA", "MAX_ORDER"]

#: Default filter time constant alpha in s; how it was chosen: docs/design-analysis.md.
DEFAULT_ALPHA = 20.0
#: Highest low-pass order (a bound, so that no order can make a design run for ever)
MAX_ORDER = 8


def relative_degree(K: float, zero: float, T1: float, T2: float) -> int:
    """Relative degree of ``K (zero s + 1) / ((T1 s + 1)(T2 s + 1))``."""
    den_degree = int(T1 != 0.0) + int(T2 != 0.0)
    return den_degree - int(zero != 0.0)


@dataclass(frozen=True)
class IdobDesign:
    """A validated Idob design and its two filters.

    Attributes
    ----------
    K, zero, T1, T2, delay : float
        The nominal model (see module docstring).
    alpha : float
        Time constant of the low-pass part of ``q`` in s.
    order : int
        Order of the low-pass part.
    fy_num, fy_den : ndarray
        ``F_y = q/g_n`` (no delay), highest power first.
    fu_num, fu_den : ndarray
        The rational part of ``F_u = q``; its delay is ``delay``.
    """

    K: float
    zero: float
    T1: float
    T2: float
    delay: float
    alpha: float
    order: int
    fy_num: np.ndarray
    fy_den: np.ndarray
    fu_num: np.ndarray
    fu_den: np.ndarray

    @property
    def rhp_zeros(self) -> tuple[float, ...]:
        """Right-half-plane zeros ``z = -1/zero`` of the nominal model."""
        return (-1.0 / self.zero,) if self.zero < 0.0 else ()

    def nominal_num_den(self):
        """``(num, den)`` of the rational part of the nominal model ``g_n``."""
        return (strip_leading_zeros(self.K * np.array([self.zero, 1.0])),
                strip_leading_zeros(np.polymul([self.T1, 1.0], [self.T2, 1.0])))


def design_idob(K: float, zero: float, T1: float, T2: float, delay: float,
                alpha: float = DEFAULT_ALPHA, order: int | None = None) -> IdobDesign:
    """Design the Idob filters of Eq. (1) for a nominal SOPDT-with-zero model.

    Parameters
    ----------
    K, zero, T1, T2, delay : float
        Nominal ``K (zero s + 1) e^{-delay s} / ((T1 s+1)(T2 s+1))``.
    alpha : float
        Low-pass time constant in s (> 0).
    order : int, optional
        Low-pass order; default the relative degree of the rational part
        (at least 1). Must be at least the relative degree so that
        ``F_y = q/g_n`` is proper, and at least 1 so that ``F_u`` is strictly
        proper (no algebraic loop inside the observer).

    Returns
    -------
    IdobDesign

    Raises
    ------
    ValueError
        Naming the parameter and the rule it breaks.
    """
    values = {"K": K, "zero": zero, "T1": T1, "T2": T2, "delay": delay,
              "alpha": alpha}
    for name, value in values.items():
        if not isinstance(value, (int, float)) or isinstance(value, bool) \
                or not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if alpha <= 0.0:
        raise ValueError(f"alpha must be > 0 (the time constant of q's "
                         f"low-pass (alpha s + 1)^order), got {alpha}")
    if K == 0.0:
        raise ValueError("K must be nonzero: F_y = q/g_n divides by the "
                         "nominal gain K")
    for name in ("T1", "T2", "delay"):
        if values[name] < 0.0:
            raise ValueError(f"{name} must be >= 0 (a time constant or delay "
                             f"of the nominal model), got {values[name]}")
    if T1 == 0.0 and T2 == 0.0 and zero != 0.0:
        raise ValueError(f"zero={zero} with T1 = T2 = 0 makes the nominal "
                         f"model improper")
    degree = relative_degree(K, zero, T1, T2)
    if degree == 0 and delay == 0.0:
        raise ValueError("a nominal model of relative degree 0 needs delay > 0: the "
                         "observer compares y with the model's output before it "
                         "sends u")
    if order is None:
        order = max(1, degree)
    if isinstance(order, bool) or not float(order).is_integer():
        raise ValueError(f"order must be an integer, got {order!r}")
    order = int(order)
    if order > MAX_ORDER:
        raise ValueError(f"order must be <= {MAX_ORDER}, got {order}")
    if order < max(1, degree):
        raise ValueError(
            f"order must be >= max(1, relative degree {degree}) of the "
            f"nominal model so that F_y = q/g_n is proper and F_u = q strictly "
            f"proper, got {order}")
    lowpass = np.array([1.0])
    for _ in range(order):
        lowpass = np.polymul(lowpass, [alpha, 1.0])
    lag = np.polymul([T1, 1.0], [T2, 1.0])
    zero_factor = np.array([abs(zero), 1.0])
    fy_num = strip_leading_zeros(lag)
    fy_den = strip_leading_zeros(K * np.polymul(zero_factor, lowpass))
    if zero < 0.0:
        fu_num = np.array([zero, 1.0])           # 1 - |zero| s
        fu_den = np.polymul([-zero, 1.0], lowpass)  # (1 + |zero| s)(...)
    else:
        fu_num = np.array([1.0])
        fu_den = lowpass
    return IdobDesign(float(K), float(zero), float(T1), float(T2), float(delay),
                      float(alpha), order, fy_num, fy_den,
                      strip_leading_zeros(fu_num), strip_leading_zeros(fu_den))
