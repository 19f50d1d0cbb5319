"""The matrix exponential by scaling and squaring with Pade approximants (numpy only).

Higham, "The scaling and squaring method for the matrix exponential
revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005: Pade degrees 3 to 13
chosen by the 1-norm, then squarings. Used by :mod:`components.runtime.lti`
(exact propagation of delayed LTI blocks) and the analysis; tested against
``scipy.linalg.expm``. FMUs run this module.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["expm"]

# Pade coefficients of degree 13 and the 1-norm bounds for degrees 3..13
# (Higham, "The scaling and squaring method for the matrix exponential
# revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005, Table 2.3).
_PADE_THETA = {3: 1.495585217958292e-2, 5: 2.539398330063230e-1,
               7: 9.504178996162932e-1, 9: 2.097847961257068e0,
               13: 5.371920351148152e0}
_PADE_COEFFS = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0,
        1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0,
        2162160.0, 110880.0, 3960.0, 90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
         1187353796428800.0, 129060195264000.0, 10559470521600.0,
         670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0,
         16380.0, 182.0, 1.0),
}


def expm(matrix: np.ndarray, max_squarings: int | None = None, work=None) -> np.ndarray:
    """Matrix exponential by scaling and squaring with Pade approximants.

    Parameters
    ----------
    matrix : ndarray, shape (n, n)
        A real square matrix.
    max_squarings : int, optional
        Refuse a matrix whose 1-norm needs more squarings (the work bound of
        an FMU call, :data:`components.runtime.work.MAX_SQUARINGS`); no limit
        by default (at most 1021 for a finite norm).
    work : WorkMeter, optional
        Counts one exponential and its squarings.

    Returns
    -------
    ndarray, shape (n, n)
        ``exp(matrix)``, accurate to a few units of round-off for the
        well-scaled matrices of this project (tested against
        ``scipy.linalg.expm``).

    Raises
    ------
    ValueError
        If ``matrix`` is not square or not finite, or needs more than
        ``max_squarings`` squarings.
    """
    a = np.asarray(matrix, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"expm needs a square matrix, got shape {a.shape}")
    n = a.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    if not np.all(np.isfinite(a)):
        raise ValueError("expm needs a finite matrix")
    with np.errstate(over="ignore"):
        norm = float(np.max(np.sum(np.abs(a), axis=0)))
    if not math.isfinite(norm):
        raise ValueError("expm: the matrix norm overflows")
    identity = np.eye(n)
    for degree in (3, 5, 7, 9):
        if norm <= _PADE_THETA[degree]:
            if work is not None:
                work.add("expm")
            return _pade_solve(a, identity, degree, 0)
    squarings = max(0, int(math.ceil(math.log2(norm / _PADE_THETA[13]))))
    if max_squarings is not None and squarings > max_squarings:
        raise ValueError(f"the matrix exponential needs {squarings} squarings (1-norm "
                         f"{norm:.3g}), more than the limit of {max_squarings}")
    if work is not None:
        work.add("expm")
        work.add("squaring", squarings)
    return _pade_solve(a / 2.0**squarings, identity, 13, squarings)


def _pade_solve(a: np.ndarray, identity: np.ndarray, degree: int,
                squarings: int) -> np.ndarray:
    b = _PADE_COEFFS[degree]
    a2 = a @ a
    if degree < 13:
        power = identity
        u = b[1] * identity
        v = b[0] * identity
        for k in range(1, degree // 2 + 1):
            power = power @ a2
            u = u + b[2 * k + 1] * power
            v = v + b[2 * k] * power
        u = a @ u
    else:
        a4 = a2 @ a2
        a6 = a4 @ a2
        u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2)
                 + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * identity)
        v = (a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2)
             + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * identity)
    result = np.linalg.solve(v - u, v + u)
    for _ in range(squarings):
        result = result @ result
    return result
