"""Eq. (1)'s known-answer models (tests/test_eq1.py, tests/test_eq1_fmus.py) and their FMU settings."""

import numpy as np

from components.runtime.coefficients import coefficient_values

# -- known answers -------------------------------------------------------------------
# model: (N, D, delay, RHP zeros, relative degree, q_b = B(s)/B(-s) with B, F_y's
# denominator without q_c = N(0) l(s) r(-s) written out by hand)
MODELS = {
    "two real RHP zeros": (
        [1.5, -3.75, 1.5],                                  # 1.5 (1 - 2s)(1 - 0.5s)
        np.polymul(np.polymul([1.0, 1.0], [3.0, 1.0]), np.polymul([0.2, 1.0], [5.0, 1.0])),
        1.2, (0.5, 2.0), 2, [1.0, -2.5, 1.0], 1.5 * np.array([1.0, 2.5, 1.0])),
    "complex RHP pair": (
        0.8 * np.polymul([1.0, -2.0, 5.0], [0.25, 1.0]),    # zeros 1 ± 2j and -4
        np.polymul([1.0, 1.2, 4.0], np.polymul([2.0, 1.0], np.polymul([0.5, 1.0], [1.0, 3.0]))),
        0.7, (1 + 2j, 1 - 2j), 2, [1.0, -2.0, 5.0], 0.8 * np.polymul([1.0, 2.0, 5.0], [0.25, 1.0])),
    "real and complex RHP, no LHP": (
        -0.4 * np.polymul([1.0, -3.0], [1.0, -1.0, 2.5]),   # zeros 3 and 0.5 ± 1.5j
        np.polymul([1.0, 0.8, 2.0], np.polymul([1.0, 1.0], [4.0, 1.0])),
        0.3, (3.0, 0.5 + 1.5j, 0.5 - 1.5j), 1, np.polymul([1.0, -3.0], [1.0, -1.0, 2.5]),
        0.4 * np.polymul([1.0, 3.0], [1.0, 1.0, 2.5])),     # (-1)^3 c = 0.4
    "minimum phase": (
        [2.0, 0.5], np.polymul([3.0, 1.0], [1.0, 1.0]), 0.5, (), 1, [1.0], [2.0, 0.5]),
}



def coefficient_settings(num, den, prefix: str = "nominal") -> dict:
    """The FMU parameters ``<prefix>_num[1..9]``, ``<prefix>_den[1..9]`` of ``num/den``."""
    return coefficient_values(prefix, np.atleast_1d(num), np.atleast_1d(den))
