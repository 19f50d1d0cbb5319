"""Stability of the full sampled 2x2 loop at a communication step H.

The loop of DESIGN section 1 with everything held over ``[t_k, t_k+1)`` is
a linear discrete-time system once the fuzzy PIs are linearised about the
origin and the saturations are left out: the four plant elements and both
Idobs' nominal models are discretised exactly with their delays
(:func:`components.runtime.lti.zoh_discretise`: a delay ``m H + tau`` splits each
step at ``tau``), the inputs' histories form delay lines, and each Idob's
``F_y`` is driven by the held residual ``y - g_n[u]`` exactly as the
runtime does. One communication step is a matrix ``M``; the loop is stable
iff the spectral radius of ``M`` (or, with a sampled fuzzy PI of period
``N H``, of ``M_hold^(N-1) M_sample``) is below one.

The paper's fuzzy PI is flat at the origin (``f(E, 0) ~ E^2/2``), so its
linearisation is zero: ``u0`` is then constant and drops out of the
small-signal loop, which leaves the two coupled Idob loops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..runtime.fuzzy_engine import MamdaniSystem
from ..runtime.fuzzy_rules import PI_SYSTEM, pi_system
from ..runtime.fuzzy_pi import DEFAULT_GAINS
from ..runtime.idob import design_idob
from ..runtime.lti import realise
from ..runtime.timing import TIME_TOLERANCE
from .discretise import zoh_discretise
from ..runtime.plant import NOMINAL, REAL, element_transfer_function
from .bisection import boundary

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


@dataclass
class _Delayed:
    phi: np.ndarray
    gamma_old: np.ndarray
    gamma_new: np.ndarray
    lag: int
    c: np.ndarray
    channel: int


def _element(num, den, delay, step, channel) -> _Delayed:
    A, B, C, D = realise(num, den)
    if D != 0.0:
        raise ValueError("plant elements and nominal models must be strictly proper")
    phi, g_old, g_new, lag = zoh_discretise(A, B, delay, step)
    return _Delayed(phi, g_old, g_new, lag, C, channel)


class LoopModel:
    """The linearised sampled loop; :meth:`monodromy` gives its transition matrix.

    Parameters
    ----------
    alpha : (float, float)
        Idob filter time constants of loops 1 and 2.
    step : float
        Communication step H (the Idobs sample at every point).
    plant, nominal : mapping
        Real and nominal elements (``g11 ... g22``).
    order : int, optional
        Idob filter order (default: relative degree).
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
    """

    def __init__(self, alpha, step: float = 0.1, plant=REAL, nominal=NOMINAL,
                 order: int | None = None, gains=None, fuzzy_sample_time: float = 1.0,
                 gradient: tuple[float, float] | None = None, output_span: int = 1,
                 inference: int = 0):
        self.step = float(step)
        self.elements = {}
        for i in (1, 2):
            for j in (1, 2):
                num, den, delay = element_transfer_function(plant[f"g{i}{j}"])
                self.elements[(i, j)] = _element(num, den, delay, step, j)
        self.models, self.filters = {}, {}
        for i in (1, 2):
            g = nominal[f"g{i}{i}"]
            design = design_idob(g.K, g.zero, g.T1, g.T2, g.delay, float(alpha[i - 1]), order)
            self.models[i] = _element(*design.nominal_num_den(), g.delay, step, i)
            A, B, C, D = realise(design.fy_num, design.fy_den)
            phi, _, gamma, _ = zoh_discretise(A, B, 0.0, step)
            self.filters[i] = (phi, gamma, C, D)
        if gradient is None:
            gradient = fuzzy_gradient(pi_system(output_span, inference))
        gains = DEFAULT_GAINS if gains is None else gains
        self.fuzzy = None
        if any(gradient):
            ratio = fuzzy_sample_time / step
            if abs(ratio - round(ratio)) > TIME_TOLERANCE or round(ratio) < 1:
                raise ValueError(f"fuzzy_sample_time {fuzzy_sample_time} must be a "
                                 f"multiple of the step {step}")
            self.fuzzy = (gains, gradient, int(round(ratio)))
        # u_{k-1} ... u_{k-L} with L the longest lag + 1 that reads channel j
        self.history = {j: max([e.lag + 1 for e in self.elements.values() if e.channel == j]
                               + [self.models[j].lag + 1]) for j in (1, 2)}
        self._layout()

    def _layout(self):
        sizes = [(("x", key), e.phi.shape[0]) for key, e in self.elements.items()]
        sizes += [(("m", i), self.models[i].phi.shape[0]) for i in (1, 2)]
        sizes += [(("f", i), self.filters[i][0].shape[0]) for i in (1, 2)]
        sizes += [(("h", j), self.history[j]) for j in (1, 2)]
        if self.fuzzy:
            sizes += [(("u0", i), 1) for i in (1, 2)] + [(("e", i), 1) for i in (1, 2)]
        self.slices, start = {}, 0
        for key, size in sizes:
            self.slices[key] = slice(start, start + size)
            start += size
        self.size = start

    def _step(self, z: np.ndarray, sample: bool) -> np.ndarray:
        s = self.slices
        out = np.zeros_like(z)
        y = {i: sum(self.elements[(i, j)].c @ z[s["x", (i, j)]] for j in (1, 2)) for i in (1, 2)}
        u0 = {1: 0.0, 2: 0.0}
        if self.fuzzy:
            gains, (a, b), _ = self.fuzzy
            for i in (1, 2):
                GE, GCE, GU = gains[i]
                u0[i] = z[s["u0", i]][0]
                e_prev = z[s["e", i]][0]
                e = -y[i]
                if sample:
                    u0[i] = u0[i] + GU * (a * GE * e + b * GCE * (e - e_prev))
                    e_prev = e
                out[s["u0", i]] = u0[i]
                out[s["e", i]] = e_prev
        u, residual = {}, {}
        for i in (1, 2):
            model = self.models[i]
            phi_f, gamma_f, c_f, d_f = self.filters[i]
            residual[i] = y[i] - model.c @ z[s["m", i]]
            d_hat = c_f @ z[s["f", i]] + d_f * residual[i]
            u[i] = u0[i] - d_hat

        def delayed(channel, lag):
            return u[channel] if lag == 0 else z[s["h", channel]][lag - 1]

        for key, e in self.elements.items():
            out[s["x", key]] = e.phi @ z[s["x", key]] + e.gamma_old * delayed(e.channel, e.lag + 1) \
                + e.gamma_new * delayed(e.channel, e.lag)
        for i in (1, 2):
            model = self.models[i]
            out[s["m", i]] = model.phi @ z[s["m", i]] + model.gamma_old * delayed(i, model.lag + 1) \
                + model.gamma_new * delayed(i, model.lag)
            phi_f, gamma_f, _, _ = self.filters[i]
            out[s["f", i]] = phi_f @ z[s["f", i]] + gamma_f * residual[i]
        for j in (1, 2):
            history = z[s["h", j]]
            out[s["h", j]] = np.concatenate(([u[j]], history[:-1]))
        return out

    def step_matrix(self, sample: bool) -> np.ndarray:
        """The one-step transition matrix (built column by column)."""
        eye = np.eye(self.size)
        return np.column_stack([self._step(eye[:, k], sample) for k in range(self.size)])

    def monodromy(self) -> np.ndarray:
        """Transition over one period of the loop (one step without a fuzzy state)."""
        if not self.fuzzy:
            return self.step_matrix(False)
        period = self.fuzzy[2]
        held = self.step_matrix(False)
        return np.linalg.matrix_power(held, period - 1) @ self.step_matrix(True)


def spectral_radius(alpha, step: float = 0.1, **kwargs) -> float:
    """Largest eigenvalue magnitude of the loop's transition: < 1 means stable."""
    return float(np.max(np.abs(np.linalg.eigvals(LoopModel(alpha, step, **kwargs).monodromy()))))


def predicted_alpha_min(step: float = 0.1, bracket=(0.5, 100.0), tolerance: float = 1e-3,
                        **kwargs) -> float:
    """The alpha (both loops) below which the sampled loop is unstable.

    Bisection on ``spectral_radius = 1`` in ``bracket``, to a relative
    ``tolerance``; assumes the loop is stable above the bound (checked at
    the bracket's ends).

    Raises
    ------
    ValueError
        If the loop is stable at the lower end or unstable at the upper end.
    """
    lo, hi = bracket
    if spectral_radius((lo, lo), step, **kwargs) < 1.0:
        raise ValueError(f"the loop is already stable at alpha = {lo}")
    if spectral_radius((hi, hi), step, **kwargs) >= 1.0:
        raise ValueError(f"the loop is unstable even at alpha = {hi}")
    return boundary(lambda a: spectral_radius((a, a), step, **kwargs) >= 1.0, lo, hi, tolerance)
