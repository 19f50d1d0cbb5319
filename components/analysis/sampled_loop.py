"""Stability of the full sampled 2x2 IDOB-FUZZY loop at a communication step H.

The loop of DESIGN section 1 with everything held over ``[t_k, t_k+1)`` is
a linear discrete-time system once the fuzzy PIs are linearised about the
origin and the saturations are left out: the plant and both Idobs are the
exact :class:`.inner_loop.SampledLoop` (elements and nominal models
discretised with their delays, delay lines, ``F_y`` on the held residual),
the fuzzy PIs its outer state. One communication step is a matrix ``M``; the loop is stable
iff the spectral radius of ``M`` (or, with a sampled fuzzy PI of period
``N H``, of ``M_hold^(N-1) M_sample``) is below one.

The paper's fuzzy PI is flat at the origin (``f(E, 0) ~ E^2/2``), so its
linearisation is zero: ``u0`` is then constant and drops out of the
small-signal loop, which leaves the two coupled Idob loops.
"""

from __future__ import annotations

from ..runtime.fuzzy_engine import MamdaniSystem
from ..runtime.fuzzy_pi import DEFAULT_GAINS
from ..runtime.fuzzy_rules import PI_SYSTEM, pi_system
from ..runtime.plant import NOMINAL, REAL
from .inner_loop import SampledLoop, alpha_boundary, steps_per_sample, transition_radius

__all__ = ["fuzzy_gradient", "LoopModel", "spectral_radius", "predicted_alpha_min"]


def fuzzy_gradient(system: MamdaniSystem = PI_SYSTEM, h: float = 1e-6) -> tuple[float, float]:
    """``(df/dE, df/dDE)``: the slopes of the fuzzy surface along its axes at the origin.

    The surfaces are odd but not smooth at the origin (``f(E, 0) = a E + b E |E| + ...``),
    so a central difference ``D(h)`` is off by ``O(h)``; ``2 D(h/2) - D(h)``
    removes that term. Values below ``10 h`` are returned as exactly 0.

    Slopes of the PI systems (:func:`~components.runtime.fuzzy_rules.pi_system`):
    span 1 min-max 0 (``f(E, 0) ~ E^2/2``); span 1 product-sum 1/3
    (``f ~ (E + DE)/3``); span 2 min-max 3/2 (``f(E, 0) = (3E - E^2) /
    (2 (1 + E - E^2))`` for ``E >= 0``; near the origin ``f ~ 3/2 (E + DE)``
    where ``E DE <= 0`` but ``3/2 max(E, DE)`` for ``E, DE > 0`` and
    ``3/2 min(E, DE)`` for ``E, DE < 0``: not differentiable, 3/2 is the
    slope along each axis); span 2 product-sum 1 (``f = E + DE`` where
    ``E DE <= 0``, ``E + DE -+ E DE`` elsewhere: the linear PI near the origin).
    """
    def slope(f):
        def central(step):
            return (f(step) - f(-step)) / (2 * step)
        return 2.0 * central(h / 2) - central(h)
    a = slope(lambda x: system(x, 0.0))
    b = slope(lambda x: system(0.0, x))
    return tuple(0.0 if abs(v) < 10 * h else float(v) for v in (a, b))


class LoopModel(SampledLoop):
    """The linearised sampled IDOB-FUZZY loop; :meth:`monodromy` gives its transition matrix.

    Parameters
    ----------
    alpha, step, plant, nominal, order
        As :class:`~components.analysis.inner_loop.SampledLoop`.
    gains : mapping, optional
        Fuzzy gains per loop ``(GE, GCE, GU)``; default the project's.
    fuzzy_sample_time : float
        The fuzzy PIs' sample time (a multiple of ``step``).
    gradient : (float, float), optional
        Linearisation of the fuzzy surface at the origin; by default
        :func:`fuzzy_gradient` of the PI system of ``output_span`` and
        ``inference``.
    output_span, inference : int
        The FuzzyPrefilter parameters of the same names (DESIGN section 6):
        the fuzzy PI whose slope at the origin the model uses; default the
        paper's (1, 0), whose slope is zero.
    idob_enabled : bool
        False: the FUZZY-only baseline (the Idobs keep estimating).
    """

    def __init__(self, alpha, step: float = 0.1, plant=REAL, nominal=NOMINAL,
                 order: int | None = None, gains=None, fuzzy_sample_time: float = 1.0,
                 gradient: tuple[float, float] | None = None, output_span: int = 1,
                 inference: int = 0, idob_enabled: bool = True):
        if gradient is None:
            gradient = fuzzy_gradient(pi_system(output_span, inference))
        gains = DEFAULT_GAINS if gains is None else gains
        self.fuzzy = None
        if any(gradient):
            self.period = steps_per_sample(fuzzy_sample_time, step, "fuzzy_sample_time")
            self.fuzzy = (gains, gradient, self.period)
        super().__init__(alpha, step, plant, nominal, order, idob_enabled)

    def _outer_layout(self) -> list:
        if not self.fuzzy:
            return []
        return [(("u0", i), 1) for i in (1, 2)] + [(("e", i), 1) for i in (1, 2)]

    def _outer(self, z, out, y_meas, r, sample: bool) -> dict:
        u0 = {1: 0.0, 2: 0.0}
        if not self.fuzzy:
            return u0
        s = self.slices
        gains, (a, b), _ = self.fuzzy
        for i in (1, 2):
            GE, GCE, GU = gains[i]
            u0[i] = z[s["u0", i]][0]
            e_prev = z[s["e", i]][0]
            e = r[i] - y_meas[i]
            if sample:
                u0[i] = u0[i] + GU * (a * GE * e + b * GCE * (e - e_prev))
                e_prev = e
            out[s["u0", i]] = u0[i]
            out[s["e", i]] = e_prev
        return u0


def spectral_radius(alpha, step: float = 0.1, **kwargs) -> float:
    """Largest eigenvalue magnitude of the fuzzy loop's transition: < 1 means stable.

    ``kwargs`` go to :class:`LoopModel`.
    """
    return transition_radius(LoopModel(alpha, step, **kwargs))


def predicted_alpha_min(step: float = 0.1, bracket=(0.5, 100.0), tolerance: float = 1e-3,
                        **kwargs) -> float:
    """The alpha (both loops) below which the sampled fuzzy loop is unstable.

    Bisection on ``spectral_radius = 1`` in ``bracket``, to a relative
    ``tolerance``; assumes the loop is stable above the bound (checked at
    the bracket's ends).

    Raises
    ------
    ValueError
        If the loop is stable at the lower end or unstable at the upper end.
    """
    return alpha_boundary(lambda a: spectral_radius((a, a), step, **kwargs), bracket, tolerance)
