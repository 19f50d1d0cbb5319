"""Exact zero-order-hold discretisation of a delayed state-space block (for the analysis).

Not run by the FMUs: the runtime propagates :class:`components.runtime.lti.DelayedLTI`
exactly between switch times instead.
"""

from __future__ import annotations

import math

import numpy as np

from ..runtime.lti import expm, switch_tolerance
from ..runtime.timing import TIME_TOLERANCE

__all__ = ["zoh_discretise"]


def zoh_discretise(A, B, delay: float, step: float):
    """Exact discretisation of ``x' = A x + B u(t - delay)`` for ``u`` held over steps.

    With ``delay = m*step + tau`` (``0 <= tau < step``), the delayed input is
    ``u_{k-m-1}`` on ``[k h, k h + tau)`` and ``u_{k-m}`` after, so

        x_{k+1} = Phi x_k + Gamma_old u_{k-m-1} + Gamma_new u_{k-m}.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n,)
    delay, step : float

    Returns
    -------
    Phi : ndarray, shape (n, n)
    Gamma_old, Gamma_new : ndarray, shape (n,)
    m : int
    """
    A, B = np.asarray(A, float), np.asarray(B, float)
    n = A.shape[0]
    m = int(math.floor(delay / step + TIME_TOLERANCE))
    tau = delay - m * step
    if tau < switch_tolerance(delay) or tau < 0.0:
        tau = 0.0

    def exact(length):
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n], aug[:n, n] = A, B
        e = expm(aug * length)
        return e[:n, :n], e[:n, n]

    phi, _ = exact(step)
    phi_rest, gamma_new = exact(step - tau)
    _, gamma_tau = exact(tau)
    return phi, phi_rest @ gamma_tau, gamma_new, m
