"""IDOB design (pure): the filters of the paper's Eq. (1) for any stable delayed model.

The nominal model is ``g_n = N(s) e^{-delay s} / D(s)`` (DESIGN section 13):
real coefficients, ``deg N <= deg D <= 8``, every pole in the open left
half-plane, no zero on the imaginary axis. Write ``N = N(0) l(s) r(s)`` with
``l(0) = r(0) = 1``, where ``r`` holds the right-half-plane zeros ``z_k`` (a
real one or a complex-conjugate pair). Eq. (1) is

    q = e^{-delay s} q_b(s) q_c(s),
    q_b = r(s)/r(-s) = prod_k (z_k - s)/(conj(z_k) + s)   (all-pass, q_b(0) = 1),
    q_c = 1/(alpha s + 1)^order,

and the observer runs the two filters

    F_y = q/g_n = D(s) q_c(s) / (N(0) l(s) r(-s))   (no delay; stable and proper:
                                                     the RHP zeros are mirrored),
    F_u = q     = r(s) q_c(s) / r(-s)               (with the delay).

``order`` defaults to ``max(1, r)`` with ``r = deg D - deg N`` the relative
degree (the paper's design case); ``order="eq1"`` selects Eq. (1) as printed,
``r + 1``. Section 5's ``K (zero s + 1)/((T1 s + 1)(T2 s + 1))`` is the special
case ``N = [K zero, K]``, ``D = (T1 s + 1)(T2 s + 1)``: :func:`design_idob`
converts it and calls :func:`design_eq1`. The runtime is
:mod:`components.runtime.idob`. Standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .polynomials import (
    AXIS_TOLERANCE, check_stable, checked_coefficients, cluster_mean, format_root, mirrored,
    on_imaginary_axis, ordered_roots, unit_dc_product,
)

__all__ = ["IdobDesign", "design_eq1", "design_idob", "design_for", "lowpass_order",
           "relative_degree",
           "DEFAULT_ALPHA", "MAX_ORDER", "MAX_DEGREE", "EQ1"]

#: Default filter time constant alpha in s; how it was chosen: docs/design-analysis.md.
DEFAULT_ALPHA = 20.0
#: Highest low-pass order (a bound, so that no order can make a design run for ever)
MAX_ORDER = 8
#: Highest degree of the nominal model's denominator (DESIGN section 13)
MAX_DEGREE = 8
#: ``order=EQ1`` selects the order of Eq. (1) as printed: relative degree + 1
EQ1 = "eq1"


def relative_degree(K: float, zero: float, T1: float, T2: float) -> int:
    """Relative degree of ``K (zero s + 1) / ((T1 s + 1)(T2 s + 1))``."""
    den_degree = int(T1 != 0.0) + int(T2 != 0.0)
    return den_degree - int(zero != 0.0)


@dataclass(frozen=True)
class IdobDesign:
    """A validated Idob design and its two filters.

    Attributes
    ----------
    K, zero, T1, T2 : float or None
        The section 5 parameters when the design came from :func:`design_idob`;
        ``None`` for a design given in coefficient form (:func:`design_eq1`).
    delay : float
        Dead time of the nominal model in s.
    alpha : float
        Time constant of the low-pass part of ``q`` in s.
    order : int
        Order of the low-pass part.
    fy_num, fy_den : ndarray
        ``F_y = q/g_n`` (no delay), highest power first.
    fu_num, fu_den : ndarray
        The rational part of ``F_u = q``; its delay is ``delay``.
    numerator, denominator : ndarray
        ``N`` and ``D`` of the nominal model, leading zeros stripped.
    rhp_zeros : tuple of float or complex
        The right-half-plane zeros of ``N`` (a complex pair as both members).
    name : str
        The model's name in error messages.
    """

    K: float | None
    zero: float | None
    T1: float | None
    T2: float | None
    delay: float
    alpha: float
    order: int
    fy_num: np.ndarray
    fy_den: np.ndarray
    fu_num: np.ndarray
    fu_den: np.ndarray
    numerator: np.ndarray
    denominator: np.ndarray
    rhp_zeros: tuple
    name: str

    def nominal_num_den(self):
        """``(num, den)`` of the rational part of the nominal model ``g_n`` (copies)."""
        return self.numerator.copy(), self.denominator.copy()


def _check_number(name: str, value) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")


def lowpass_order(degree: int, order=None) -> int:
    """The order of ``q_c`` for a nominal model of relative degree ``degree``.

    Parameters
    ----------
    degree : int
        Relative degree ``deg D - deg N`` (>= 0).
    order : int, "eq1" or None
        ``None``: ``max(1, degree)``, the smallest order for which
        ``F_y = q/g_n`` is proper and ``F_u = q`` strictly proper (the
        paper's design case); ``"eq1"`` (:data:`EQ1`): ``degree + 1``, Eq. (1)
        as printed; an integer: that order.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        If the order is not an integer, exceeds :data:`MAX_ORDER` or is below
        ``max(1, degree)``.
    """
    if isinstance(order, str):
        if order != EQ1:
            raise ValueError(f"order must be an integer, None or {EQ1!r}, got {order!r}")
        order = degree + 1
    elif order is None:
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
    return order


def _checked_model(num, den, name: str):
    """``(N, D, lhp, rhp)``: the checked coefficients and the zeros of ``N`` by side."""
    N = checked_coefficients(num, f"{name}: the numerator N")
    D = checked_coefficients(den, f"{name}: the denominator D")
    if D.size - 1 > MAX_DEGREE:
        raise ValueError(f"{name}: deg D = {D.size - 1} exceeds {MAX_DEGREE} "
                         f"(deg N <= deg D <= {MAX_DEGREE})")
    if N.size > D.size:
        raise ValueError(f"{name}: deg N = {N.size - 1} > deg D = {D.size - 1} makes "
                         f"the nominal model improper (deg N <= deg D <= {MAX_DEGREE})")
    check_stable(D, name)
    lhp, rhp = [], []
    roots = ordered_roots(N, f"{name}: the roots of N")
    for zero in roots:
        mean, spread = cluster_mean(zero, roots)
        if on_imaginary_axis(mean, spread):
            why = ("g_n(0) = 0 leaves no inverse at steady state" if mean == 0.0
                   else f"|Re s| <= {AXIS_TOLERANCE:g} |s|, so q cannot cancel it")
            raise ValueError(f"{name}: the zero s = {format_root(mean)} lies on the "
                             f"imaginary axis: {why}")
        (rhp if zero.real > 0.0 else lhp).append(zero)
    return N, D, lhp, rhp


def design_eq1(num, den, delay: float, alpha: float = DEFAULT_ALPHA, order=None,
               name: str = "g_n") -> IdobDesign:
    """Design the Idob filters of Eq. (1) for ``g_n = N(s) e^{-delay s} / D(s)``.

    Parameters
    ----------
    num, den : sequence of float
        ``N`` and ``D``, highest power first (as ``scipy.signal``): real,
        finite, ``deg N <= deg D <=`` :data:`MAX_DEGREE`, ``D`` stable.
    delay : float
        Dead time in s (>= 0; > 0 when ``deg N = deg D``).
    alpha : float
        Low-pass time constant in s (> 0).
    order : int, "eq1" or None
        Order of ``q_c``, resolved by :func:`lowpass_order`: default
        ``max(1, deg D - deg N)``, ``"eq1"`` for ``deg D - deg N + 1``.
    name : str
        The model's name in error messages (e.g. ``"g11"``).

    Returns
    -------
    IdobDesign
        With ``K = zero = T1 = T2 = None``.

    Raises
    ------
    ValueError
        Naming the model and the rule it breaks: coefficients not real and
        finite, degrees out of range, a pole not in the open left
        half-plane, a zero on the imaginary axis (the origin included), or
        an invalid ``alpha``, ``delay`` or ``order``.
    """
    for what, value in (("delay", delay), ("alpha", alpha)):
        _check_number(what, value)
    if alpha <= 0.0:
        raise ValueError(f"alpha must be > 0 (the time constant of q's "
                         f"low-pass (alpha s + 1)^order), got {alpha}")
    if delay < 0.0:
        raise ValueError(f"delay must be >= 0 (a time constant or delay "
                         f"of the nominal model), got {delay}")
    N, D, lhp, rhp = _checked_model(num, den, name)
    degree = D.size - N.size
    if degree == 0 and delay == 0.0:
        raise ValueError(f"{name}: a nominal model of relative degree 0 needs delay > 0: "
                         f"the observer compares y with the model's output before it "
                         f"sends u")
    order = lowpass_order(degree, order)
    # N = N(0) l r with l(0) = r(0) = 1; taken from N itself when one side is empty
    # (exact for section 5's models), else the side with fewer roots from its roots and
    # the other divided out of N (a repeated root is found only to ~eps^(1/m), so the
    # side that holds it is better divided out than rebuilt)
    gain, unit = N[-1], N / N[-1]
    one = np.array([1.0])
    if not rhp:
        lhp_part, rhp_part = unit, one
    elif not lhp:
        lhp_part, rhp_part = one, unit
    elif len(rhp) <= len(lhp):
        rhp_part = unit_dc_product(rhp)
        lhp_part = np.polydiv(unit, rhp_part)[0]
    else:
        lhp_part = unit_dc_product(lhp)
        rhp_part = np.polydiv(unit, lhp_part)[0]
    rhp_mirrored = mirrored(rhp_part)
    lowpass = one
    for _ in range(order):
        lowpass = np.polymul(lowpass, [alpha, 1.0])
    fy_den = gain * np.polymul(np.polymul(lhp_part, rhp_mirrored), lowpass)
    zeros = tuple(z.real if z.imag == 0.0 else z for z in rhp)
    return IdobDesign(None, None, None, None, float(delay), float(alpha), order,
                      D.copy(), fy_den, rhp_part.copy(), np.polymul(rhp_mirrored, lowpass),
                      N, D, zeros, str(name))


def design_idob(K: float, zero: float, T1: float, T2: float, delay: float,
                alpha: float = DEFAULT_ALPHA, order=None, name: str = "g_n") -> IdobDesign:
    """Design the Idob filters of Eq. (1) for a nominal SOPDT-with-zero model.

    Converts ``K (zero s + 1) e^{-delay s} / ((T1 s+1)(T2 s+1))`` to
    ``N = [K zero, K]``, ``D = (T1 s + 1)(T2 s + 1)`` and calls
    :func:`design_eq1`.

    Parameters
    ----------
    K, zero, T1, T2, delay : float
        The nominal model; ``zero < 0`` is a right-half-plane zero at ``-1/zero``.
    alpha : float
        Low-pass time constant in s (> 0).
    order : int, "eq1" or None
        Low-pass order (:func:`lowpass_order`); default the relative degree
        of the rational part (at least 1). Must be at least the relative
        degree so that ``F_y = q/g_n`` is proper, and at least 1 so that
        ``F_u`` is strictly proper (no algebraic loop inside the observer).
    name : str
        The model's name in error messages.

    Returns
    -------
    IdobDesign
        With the section 5 parameters ``K, zero, T1, T2`` filled in.

    Raises
    ------
    ValueError
        Naming the parameter and the rule it breaks.
    """
    values = {"K": K, "zero": zero, "T1": T1, "T2": T2}
    for what, value in values.items():
        _check_number(what, value)
    if K == 0.0:
        raise ValueError("K must be nonzero: F_y = q/g_n divides by the "
                         "nominal gain K")
    for what in ("T1", "T2"):
        if values[what] < 0.0:
            raise ValueError(f"{what} must be >= 0 (a time constant or delay "
                             f"of the nominal model), got {values[what]}")
    if T1 == 0.0 and T2 == 0.0 and zero != 0.0:
        raise ValueError(f"zero={zero} with T1 = T2 = 0 makes the nominal "
                         f"model improper")
    design = design_eq1(K * np.array([zero, 1.0]), np.polymul([T1, 1.0], [T2, 1.0]),
                        delay, alpha, order, name)
    return dataclasses.replace(design, K=float(K), zero=float(zero), T1=float(T1),
                               T2=float(T2))


def design_for(element, alpha: float = DEFAULT_ALPHA, order=None,
               name: str = "g_n") -> IdobDesign:
    """The Idob design for a nominal element in either form.

    Parameters
    ----------
    element : ElementParameters or RationalElement
        Section 5's ``K, zero, T1, T2, delay`` (:func:`design_idob`) or the coefficient
        form's ``num, den, delay`` (:func:`design_eq1`), as in
        :mod:`components.runtime.plant`.
    alpha, order, name
        As for :func:`design_eq1`.

    Returns
    -------
    IdobDesign
    """
    from .plant import RationalElement      # (plant imports nothing of this module)
    if not isinstance(element, RationalElement):
        return design_idob(element.K, element.zero, element.T1, element.T2, element.delay,
                           alpha, order, name)
    return design_eq1(element.num, element.den, element.delay, alpha, order, name)
