"""ISE of a unit output step under the nominal Idob.

On the nominal model with ``u0 = 0`` the Idob loop gives ``y = (1 - q) d_out``,
so a unit output step leaves ``e(t) = 1 - q_step(t)``: 1 during the delay
``theta``, then ``1 - r(t - theta)`` with ``r`` the step response of the
rational part ``R = A(s)/(alpha s + 1)^order`` (``R(0) = 1``). Hence

    ISE = theta + || (1 - R(s)) / s ||_2^2,

and ``(1 - R)/s`` is strictly proper and stable, so its H2 norm comes from a
Lyapunov equation. For small alpha this tends to ``theta + 2 sum 1/z_k +
c_r alpha`` (each right-half-plane zero ``z_k`` costs ``2/z_k``).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..runtime.idob import IdobDesign
from ..runtime.lti import realise, strip_leading_zeros

__all__ = ["h2_norm_squared", "predicted_ise"]


def h2_norm_squared(num, den) -> float:
    """``int_0^inf h(t)^2 dt`` of a stable, strictly proper ``num/den``."""
    A, B, C, D = realise(num, den)
    if D != 0.0:
        raise ValueError("the H2 norm needs a strictly proper transfer function")
    if np.any(np.linalg.eigvals(A).real >= 0.0):
        raise ValueError("the H2 norm needs a stable transfer function")
    P = scipy.linalg.solve_continuous_lyapunov(A, -np.outer(B, B))
    return float(C @ P @ C)


def predicted_ise(design: IdobDesign) -> float:
    """Exact ISE of ``y = (1 - q) 1(t)`` for the Idob ``design``."""
    num, den = design.fu_num, design.fu_den           # R = A/(alpha s + 1)^order
    n = len(den)
    difference = np.polysub(den, np.concatenate((np.zeros(n - len(num)), num)))
    if abs(difference[-1]) > 1e-12 * np.max(np.abs(den)):
        raise ValueError("q must have unit static gain")
    reduced = strip_leading_zeros(difference[:-1])      # (den - num)/s
    return design.delay + h2_norm_squared(reduced, den)
