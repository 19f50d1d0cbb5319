"""Exact stability of the sampled IDOB-MPC loop (DESIGN 1 and 6b) at a communication step H.

Without limits (the default) the MpcPrefilter is linear: at a sample, with
the past moves ``du(k-1) ... du(k-N)`` it keeps (``N`` = the design's
``settle``), its first move is

    du(k) = K_mpc (R - Y0) = E (r - y_meas) - G [du(k-1); ...; du(k-N)],

where ``K_mpc`` is the design's ``gain`` (2 x 2Np), ``E`` sums its 2x2
blocks over the horizon (``r`` and ``y_meas`` are repeated in ``R - Y0``) and
``G = K_mpc F`` with the free response ``F[(j, a), (l, b)] = S_ab(j + l) -
S_ab(l)`` from the design's exact step response ``S``. ``u0`` is then
``u0 + du(k)``, the moves shift by one, and both are held until the next
sample ``T/H`` steps later. Added to the exact plant and Idobs of
:class:`.inner_loop.SampledLoop`, one MPC period is the matrix
``M_held^(T/H - 1) M_sample``: no linearisation, so the loop is stable iff
its spectral radius is below one and, from the zero state, the model
reproduces the reference simulator's trajectories to round-off (for the
exogenous inputs of :data:`.inner_loop.EXOGENOUS`).

With the Idobs disabled (``u = u0``, the estimation runs on) the radius is
that of MPC alone; it then also contains the Idobs' own stable modes
(nominal model poles, ``exp(-H/alpha)``), which never reach the loop.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..runtime.mpc_design import MpcDesign, design_mpc
from ..runtime.plant import NOMINAL, REAL
from .inner_loop import SampledLoop, alpha_boundary, steps_per_sample, transition_radius

__all__ = ["mpc_feedback", "MpcLoopModel", "spectral_radius", "predicted_alpha_min",
           "mpc_alone_spectral_radius"]


@lru_cache(maxsize=4)
def _default_design(nominal: tuple) -> MpcDesign:
    """The paper's MPC settings (T = 5 s, Np = 60, Nc = 20, the weights) with the nominal
    model ``nominal`` (``(name, ElementParameters)`` pairs) as the MPC's model (DESIGN 13:
    the MPC's model is the nominal plant)."""
    return design_mpc(dict(nominal))


def mpc_feedback(design: MpcDesign) -> tuple[np.ndarray, np.ndarray]:
    """``(E, G)``: the first move is ``du(k) = E (r - y_meas) - G past``.

    Parameters
    ----------
    design : MpcDesign
        From :func:`components.runtime.mpc_design.design_mpc` (its ``gain`` and ``S``).

    Returns
    -------
    E : ndarray, shape (2, 2)
        Gain of the set-point error ``r - y_meas``.
    G : ndarray, shape (2, 2 settle)
        Gain of the past moves ``past = [du1(k-1), du2(k-1), du1(k-2), ...]``.
    """
    Np, N = design.Np, design.settle
    gain = design.gain                                        # columns (j, a), j = 1..Np
    error_gain = gain.reshape(2, Np, 2).sum(axis=1)
    j, lag = np.arange(1, Np + 1), np.arange(1, N + 1)
    free = design.S[j[:, None] + lag[None, :]] - design.S[lag][None]   # [j, l, a, b]
    free = free.transpose(0, 2, 1, 3).reshape(2 * Np, 2 * N)
    return error_gain, gain @ free


class MpcLoopModel(SampledLoop):
    """The sampled IDOB-MPC loop; :meth:`monodromy` is its transition over one MPC period.

    Parameters
    ----------
    alpha, step, plant, nominal, order
        As :class:`~components.analysis.inner_loop.SampledLoop`.
    idob_enabled : bool
        False: MPC alone (``u = u0``, the Idobs keep estimating).
    design : MpcDesign, optional
        The MPC (default :func:`~components.runtime.mpc_design.design_mpc`
        with the seed's values on ``nominal``, the MPC's model); its ``sample_time``
        must be a multiple of ``step``.

    Raises
    ------
    ValueError
        If the MPC's sample time is not a whole number of steps.
    """

    def __init__(self, alpha, step: float = 0.1, plant=REAL, nominal=NOMINAL,
                 order: int | None = None, idob_enabled: bool = True,
                 design: MpcDesign | None = None):
        self.design = _default_design(tuple(sorted(dict(nominal).items()))) \
            if design is None else design
        if not isinstance(self.design, MpcDesign):
            raise TypeError(f"design must be an MpcDesign, got {type(self.design).__name__}")
        self.period = steps_per_sample(self.design.sample_time, float(step), "the MPC sample_time")
        self.error_gain, self.memory_gain = mpc_feedback(self.design)
        super().__init__(alpha, step, plant, nominal, order, idob_enabled)

    def _outer_layout(self) -> list:
        return [(("u0",), 2), (("moves",), 2 * self.design.settle)]

    def _outer(self, z, out, y_meas, r, sample: bool) -> dict:
        s = self.slices
        u0, moves = z[s["u0",]], z[s["moves",]]
        if sample:
            error = np.array([r[1] - y_meas[1], r[2] - y_meas[2]])
            du = self.error_gain @ error - self.memory_gain @ moves
            u0 = u0 + du
            moves = np.concatenate((du, moves[:-2]))
        out[s["u0",]] = u0
        out[s["moves",]] = moves
        return {1: u0[0], 2: u0[1]}


def spectral_radius(alpha, step: float = 0.1, **kwargs) -> float:
    """Spectral radius of the IDOB-MPC loop over one MPC period: < 1 means stable.

    Parameters
    ----------
    alpha : (float, float)
    step : float
    **kwargs
        Further arguments of :class:`MpcLoopModel`.
    """
    return transition_radius(MpcLoopModel(alpha, step, **kwargs))


def predicted_alpha_min(step: float = 0.1, bracket=(0.5, 100.0), tolerance: float = 1e-3,
                        **kwargs) -> float:
    """The alpha (both loops) below which the IDOB-MPC loop is unstable.

    Bisection on :func:`spectral_radius` ``= 1`` in ``bracket`` to a relative
    ``tolerance``; ``kwargs`` go to :class:`MpcLoopModel`.

    Raises
    ------
    ValueError
        If the loop is stable at the lower end or unstable at the upper end.
    """
    return alpha_boundary(lambda a: spectral_radius((a, a), step, **kwargs), bracket, tolerance)


def mpc_alone_spectral_radius(step: float = 0.1, alpha=(15.0, 15.0), **kwargs) -> float:
    """Spectral radius of MPC alone (Idobs disabled); ``alpha`` only moves the Idobs' own modes.

    ``kwargs`` go to :class:`MpcLoopModel`.
    """
    return spectral_radius(alpha, step, idob_enabled=False, **kwargs)
