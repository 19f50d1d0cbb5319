"""State-space realisation of a proper rational transfer function (controllable form).

Used by :mod:`components.runtime.lti` and the analysis. numpy only; FMUs run it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["strip_leading_zeros", "realise"]


def strip_leading_zeros(coefficients) -> np.ndarray:
    """Drop leading zero coefficients of a polynomial (highest power first).

    Parameters
    ----------
    coefficients : sequence of float
        Polynomial coefficients, highest power first.

    Returns
    -------
    ndarray
        The coefficients without leading zeros; ``[0.0]`` for the zero
        polynomial.
    """
    c = np.atleast_1d(np.asarray(coefficients, dtype=float))
    nonzero = np.flatnonzero(c)
    if nonzero.size == 0:
        return np.zeros(1)
    return c[nonzero[0]:]


def realise(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Controllable canonical realisation of a proper ``num/den``.

    Parameters
    ----------
    num, den : sequence of float
        Numerator and denominator coefficients, highest power first.

    Returns
    -------
    A, B, C : ndarray
        Shapes (n, n), (n,), (n,) with ``n = deg den``.
    D : float
        The direct feedthrough.

    Raises
    ------
    ValueError
        If the denominator is zero, the function is improper or a
        coefficient is not finite.
    """
    num = strip_leading_zeros(num)
    den = strip_leading_zeros(den)
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise ValueError("transfer function coefficients must be finite")
    if den[0] == 0.0:
        raise ValueError("the denominator polynomial is zero")
    n = den.size - 1
    if num.size - 1 > n:
        raise ValueError(
            f"transfer function is improper: numerator degree {num.size - 1} "
            f"exceeds denominator degree {n}")
    a = den[1:] / den[0]
    b = np.zeros(n + 1)
    b[n + 1 - num.size:] = num / den[0]
    d = float(b[0])
    c = b[1:] - d * a
    A = np.zeros((n, n))
    if n:
        A[0, :] = -a
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros(n)
    if n:
        B[0] = 1.0
    return A, B, c.copy(), d
