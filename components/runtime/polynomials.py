"""Real polynomials for the Idob design (pure): checked coefficients, roots, factors.

Polynomials are coefficient vectors, highest power first (as ``numpy.polyval``
and ``scipy.signal``). This module checks a coefficient vector, sorts the
roots of a real polynomial into real roots and complex-conjugate pairs,
builds the real factors normalised to 1 at ``s = 0``, mirrors a polynomial
(``p(s) -> p(-s)``) and formats roots for error messages. It is what
:mod:`components.runtime.idob_design` factorises the nominal model with.
Standard library and numpy only.
"""

from __future__ import annotations

import numpy as np

from .realisation import strip_leading_zeros

__all__ = ["AXIS_TOLERANCE", "checked_coefficients", "root_groups", "on_imaginary_axis",
           "check_stable", "unit_dc_factor", "mirrored", "format_root"]

#: A root ``s`` with ``|Re s| <= AXIS_TOLERANCE * |s|`` counts as on the imaginary
#: axis (the origin included): simple roots are found to ~1e-15 relative, so a
#: root on the axis never escapes, and a genuine root this close to the axis
#: would leave a filter pole just as close to it.
AXIS_TOLERANCE = 1e-8


def checked_coefficients(values, what: str) -> np.ndarray:
    """A polynomial's coefficients as a fresh float vector without leading zeros.

    Parameters
    ----------
    values : float or sequence of float
        Coefficients, highest power first (a scalar is a constant).
    what : str
        How the polynomial is named in an error message (e.g. ``"g11: the numerator"``).

    Returns
    -------
    ndarray
        1-D float coefficients, first one nonzero.

    Raises
    ------
    ValueError
        If the coefficients are not real, not finite, not a 1-D sequence, or
        all zero.
    """
    try:
        raw = np.asarray(values)
        if raw.dtype.kind not in "iuf":
            raise TypeError
        c = np.atleast_1d(np.array(raw, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a sequence of real numbers, got {values!r}") from None
    if c.ndim != 1 or c.size == 0:
        raise ValueError(f"{what} must be a non-empty 1-D sequence of coefficients, got {values!r}")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{what} has a non-finite coefficient: {c.tolist()}")
    c = strip_leading_zeros(c)
    if c[0] == 0.0:
        raise ValueError(f"{what} is the zero polynomial")
    return c


def root_groups(coefficients) -> tuple[list[float], list[complex]]:
    """The roots of a real polynomial: the real ones and one of each conjugate pair.

    Parameters
    ----------
    coefficients : sequence of float
        Real coefficients, highest power first, first one nonzero.

    Returns
    -------
    real : list of float
        The real roots, with multiplicity.
    pairs : list of complex
        The member with positive imaginary part of each complex-conjugate
        pair (LAPACK returns the eigenvalues of a real matrix in exact
        conjugate pairs, so the partner is ``conj`` of it).
    """
    roots = np.roots(np.asarray(coefficients, dtype=float))
    real = [float(z.real) for z in roots if z.imag == 0.0]
    pairs = [complex(z) for z in roots if z.imag > 0.0]
    return real, pairs


def on_imaginary_axis(root: complex) -> bool:
    """Whether ``root`` lies on the imaginary axis (see :data:`AXIS_TOLERANCE`)."""
    return abs(root.real) <= AXIS_TOLERANCE * abs(root)


def check_stable(den, name: str) -> None:
    """Refuse a denominator with a pole outside the open left half-plane.

    Parameters
    ----------
    den : sequence of float
        ``D``, highest power first, first coefficient nonzero.
    name : str
        The model's name in the message.

    Raises
    ------
    ValueError
        Naming the model and the pole: one on the imaginary axis (the origin
        included) or one in the right half-plane.
    """
    for pole in sum(root_groups(den), []):
        if on_imaginary_axis(pole):
            raise ValueError(f"{name}: the pole s = {format_root(pole)} lies on the "
                             f"imaginary axis: Eq. (1) is for stable plants")
        if pole.real > 0.0:
            raise ValueError(f"{name}: unstable pole s = {format_root(pole)} (right "
                             f"half-plane): Eq. (1) is for stable plants")


def unit_dc_factor(root: complex) -> np.ndarray:
    """The real factor with root ``root`` (and ``conj(root)``), equal to 1 at ``s = 0``.

    Parameters
    ----------
    root : complex
        A nonzero root; a real one (imaginary part 0) or the representative of
        a complex-conjugate pair.

    Returns
    -------
    ndarray
        ``[-1/z, 1]`` for a real root ``z``; ``[1/|z|^2, -2 Re(z)/|z|^2, 1]``
        (that is ``(s - z)(s - conj z)/|z|^2``) for a pair.
    """
    root = complex(root)
    if root.imag == 0.0:
        return np.array([-1.0 / root.real, 1.0])
    magnitude2 = root.real * root.real + root.imag * root.imag
    return np.array([1.0 / magnitude2, -2.0 * root.real / magnitude2, 1.0])


def mirrored(coefficients) -> np.ndarray:
    """``p(-s)`` for ``p(s)``: the coefficients of odd powers change sign.

    Parameters
    ----------
    coefficients : sequence of float
        ``p``, highest power first.

    Returns
    -------
    ndarray
        ``p(-s)``, whose roots are those of ``p`` reflected through the
        imaginary axis.
    """
    c = np.array(coefficients, dtype=float)
    odd = np.arange(c.size - 1, -1, -1) % 2 == 1
    c[odd] = -c[odd]
    return c


def format_root(root: complex) -> str:
    """``"2.5"`` for a real root, ``"1 ± 2j"`` for a complex-conjugate pair.

    A real part within :func:`on_imaginary_axis` of 0 is shown as 0 (it is
    root-finding round-off).
    """
    root = complex(root)
    real = 0.0 if on_imaginary_axis(root) else root.real
    if root.imag == 0.0:
        return f"{real:.6g}"
    return f"{real:.6g} ± {abs(root.imag):.6g}j"
