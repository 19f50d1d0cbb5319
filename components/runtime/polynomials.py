"""Real polynomials for the Idob design and the plant (pure): checked coefficients, roots.

Polynomials are coefficient vectors, highest power first (as ``numpy.polyval``
and ``scipy.signal``). This module checks a coefficient vector, finds the roots of a
real polynomial in the order refusals name them, tests them against the imaginary
axis (a repeated root by its cluster's mean), refuses an unstable denominator
(:func:`check_stable`: the Idob's model and the plant's elements), builds the real
factors normalised to 1 at ``s = 0``, mirrors a polynomial (``p(s) -> p(-s)``) and
formats roots for error messages. It is what :mod:`components.runtime.idob_design`
factorises the nominal model with; ``components/native/eq1.c`` does the same in C.
Standard library and numpy only.
"""

from __future__ import annotations

import numpy as np

from .realisation import strip_leading_zeros

__all__ = ["AXIS_TOLERANCE", "CLUSTER", "checked_coefficients", "ordered_roots",
           "cluster_mean", "on_imaginary_axis", "check_stable", "unit_dc_product",
           "unit_dc_factor", "mirrored", "format_root"]

#: A root ``s`` with ``|Re s| <= AXIS_TOLERANCE * |s|`` counts as on the imaginary
#: axis (the origin included): simple roots are found to ~1e-15 relative, so a
#: root on the axis never escapes, and a genuine root this close to the axis
#: would leave a filter pole just as close to it.
AXIS_TOLERANCE = 1e-8
#: roots within this distance (relative) of each other are one cluster for the axis
#: test (:func:`cluster_mean`)
CLUSTER = 1e-3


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


def ordered_roots(coefficients, what: str) -> list[complex]:
    """Every root of a real polynomial, in the order a refusal names them.

    Parameters
    ----------
    coefficients : sequence of float
        Real coefficients, highest power first, first one nonzero.
    what : str
        The polynomial in the message (``"g11: the roots of D"``).

    Returns
    -------
    list of complex
        Both members of each complex-conjugate pair (LAPACK returns the eigenvalues
        of a real matrix with real ones exactly real and pairs exactly conjugate);
        roots at the origin first, then by falling real part (taken as 0 within
        :data:`AXIS_TOLERANCE`), then by falling imaginary part
        (components/native/eq1.c orders them alike).

    Raises
    ------
    ValueError
        ``"<what> did not converge ..."`` if the eigenvalue solver fails or returns a
        non-finite root (coefficients that span too wide a range).
    """
    try:
        with np.errstate(all="ignore"):
            roots = np.roots(np.asarray(coefficients, dtype=float))
    except np.linalg.LinAlgError:
        roots = None
    if roots is None or not np.all(np.isfinite(roots)):
        raise ValueError(f"{what} did not converge (the coefficients span too wide a range)")
    return sorted((complex(z) for z in roots), key=_refusal_order)


def _refusal_order(z: complex) -> tuple:
    # the origin first, then by falling real part (0 within the axis test), then imaginary
    return (z != 0, -(0.0 if on_imaginary_axis(z) else z.real), -z.imag)


def cluster_mean(root: complex, roots) -> tuple[complex, float]:
    """The mean of the roots within :data:`CLUSTER` (relative) of ``root`` and their spread.

    A root of multiplicity m is found only to about eps^(1/m) relative, so a repeated
    root on the imaginary axis can come back off it, on either side.

    Returns
    -------
    mean : complex
        Of the cluster, ``root`` included.
    spread : float
        The largest distance of a member from the mean (0 for a simple root).
    """
    near = [z for z in roots if abs(z - root) <= CLUSTER * abs(root)]
    mean = sum(near) / len(near)
    return mean, max(abs(z - mean) for z in near)


def on_imaginary_axis(root: complex, spread: float = 0.0) -> bool:
    """Whether ``root`` lies on the imaginary axis: ``|Re s| <= AXIS_TOLERANCE |s| + spread``.

    ``spread`` (:func:`cluster_mean`) is how far the roots of a repeated root scatter: the
    axis within it counts as through it.
    """
    return abs(root.real) <= AXIS_TOLERANCE * abs(root) + spread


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
        Naming the model and the first pole in :func:`ordered_roots`' order that is on
        the imaginary axis (the origin included; a repeated pole by its cluster,
        :func:`cluster_mean`) or in the right half-plane; or saying that the roots did
        not converge.
    """
    roots = ordered_roots(den, f"{name}: the roots of D")
    for pole in roots:
        mean, spread = cluster_mean(pole, roots)
        if on_imaginary_axis(mean, spread):
            raise ValueError(f"{name}: the pole s = {format_root(mean)} lies on the "
                             f"imaginary axis: Eq. (1) is for stable plants")
        if pole.real > 0.0:
            raise ValueError(f"{name}: unstable pole s = {format_root(pole)} (right "
                             f"half-plane): Eq. (1) is for stable plants")


def unit_dc_product(roots) -> np.ndarray:
    """The real polynomial with these roots (pairs given by both members), 1 at ``s = 0``:
    the product of :func:`unit_dc_factor` over the real roots and one member of each pair."""
    result = np.array([1.0])
    for root in roots:
        if root.imag >= 0.0:
            result = np.polymul(result, unit_dc_factor(root))
    return result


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
