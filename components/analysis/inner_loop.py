"""The plant and both Idobs of a sampled loop as one exact linear step (shared by the outer loops).

With everything held over ``[t_k, t_k+1)`` and no saturation, the inner loop
of DESIGN section 1 is a linear discrete-time system: the four plant
elements and both Idobs' nominal models are discretised exactly with their
delays (:func:`.discretise.zoh_discretise`: a delay ``m H + tau`` splits each
step at ``tau``), the inputs' histories form delay lines, and each Idob's
``F_y`` is driven by the held residual ``y_meas - g_n[u]`` exactly as the
runtime does (``u = u0 - d_hat`` when enabled, ``u = u0`` otherwise; the
estimation runs on in both cases). :class:`SampledLoop` is that part; an outer
loop (the fuzzy PIs of :mod:`.sampled_loop`, the MPC of :mod:`.mpc_loop`)
subclasses it with its own state and its sampling period in steps.

One communication step is ``z' = Phi z + Gamma w``, ``s = C z + D w`` with the
exogenous inputs ``w`` of :data:`EXOGENOUS` (set points, output
disturbances, measurement noise; ``d_in`` is not modelled) and the signals
``s`` of :data:`SIGNALS` at ``t_k``. Over one outer period of ``P`` steps
(the outer loop samples at step 0) the transition is
``Phi_held^(P-1) Phi_sample``; the loop is stable iff its spectral radius is
below one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..runtime.idob_design import design_for
from ..runtime.lti import realise
from ..runtime.plant import NOMINAL, REAL, element_transfer_function
from ..runtime.timing import TIME_TOLERANCE
from .bisection import boundary
from .discretise import zoh_discretise

__all__ = ["EXOGENOUS", "SIGNALS", "SampledLoop", "steps_per_sample", "transition_radius",
           "alpha_boundary"]

#: exogenous inputs of one step, in the order of ``w``
EXOGENOUS = ("r1", "r2", "d_out1", "d_out2", "n1", "n2")
#: signals at a communication point, in the order of ``s``: true outputs, u, u0, d_hat
SIGNALS = ("y1", "y2", "u1", "u2", "u01", "u02", "d_hat1", "d_hat2")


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


def steps_per_sample(sample_time: float, step: float, name: str) -> int:
    """``sample_time / step`` as a positive integer.

    Raises
    ------
    ValueError
        Naming ``name`` if the sample time is not a whole number of steps.
    """
    ratio = sample_time / step
    if abs(ratio - round(ratio)) > TIME_TOLERANCE or round(ratio) < 1:
        raise ValueError(f"{name} {sample_time} must be a multiple of the step {step}")
    return int(round(ratio))


class SampledLoop:
    """Plant and Idobs at step H, with a hook for an outer loop's state.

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
    idob_enabled : bool
        False: ``u = u0`` (the Idobs keep estimating), the outer loop alone.

    Attributes
    ----------
    period : int or None
        Steps per outer sample (None: no outer state; every step is alike).
    slices : dict
        State block -> slice of ``z``; ``size`` is the length of ``z``.

    Subclasses set ``period`` and override :meth:`_outer_layout` and
    :meth:`_outer` (both called from here).
    """

    period: int | None = None

    def __init__(self, alpha, step: float = 0.1, plant=REAL, nominal=NOMINAL,
                 order: int | None = None, idob_enabled: bool = True):
        self.step = float(step)
        self.idob_enabled = bool(idob_enabled)
        self.elements = {}
        for i in (1, 2):
            for j in (1, 2):
                num, den, delay = element_transfer_function(plant[f"g{i}{j}"])
                self.elements[(i, j)] = _element(num, den, delay, step, j)
        self.models, self.filters = {}, {}
        for i in (1, 2):
            g = nominal[f"g{i}{i}"]
            design = design_for(g, float(alpha[i - 1]), order)
            self.models[i] = _element(*design.nominal_num_den(), g.delay, step, i)
            A, B, C, D = realise(design.fy_num, design.fy_den)
            phi, _, gamma, _ = zoh_discretise(A, B, 0.0, step)
            self.filters[i] = (phi, gamma, C, D)
        # u_{k-1} ... u_{k-L} with L the longest lag + 1 that reads channel j
        self.history = {j: max([e.lag + 1 for e in self.elements.values() if e.channel == j]
                               + [self.models[j].lag + 1]) for j in (1, 2)}
        self._layout()

    def _outer_layout(self) -> list:
        """``[(key, size), ...]``: the outer loop's state blocks (none here)."""
        return []

    def _outer(self, z, out, y_meas, r, sample: bool) -> dict:
        """Write the outer state's next value into ``out``; return ``{i: u0_i}`` at ``t_k``."""
        return {1: 0.0, 2: 0.0}

    def _layout(self):
        sizes = [(("x", key), e.phi.shape[0]) for key, e in self.elements.items()]
        sizes += [(("m", i), self.models[i].phi.shape[0]) for i in (1, 2)]
        sizes += [(("f", i), self.filters[i][0].shape[0]) for i in (1, 2)]
        sizes += [(("h", j), self.history[j]) for j in (1, 2)]
        sizes += self._outer_layout()
        self.slices, start = {}, 0
        for key, size in sizes:
            self.slices[key] = slice(start, start + size)
            start += size
        self.size = start

    def _evaluate(self, z: np.ndarray, w: np.ndarray, sample: bool):
        """``(z', s)``: the state after one step and the signals at ``t_k``.

        ``z`` (and ``w``) may hold one state per column: the step is linear, so the
        columns of the identity give the step's matrices in one call.
        """
        s = self.slices
        out = np.zeros_like(z)
        x = dict(zip(EXOGENOUS, w))
        y = {i: sum(self.elements[(i, j)].c @ z[s["x", (i, j)]] for j in (1, 2)) for i in (1, 2)}
        y = {i: y[i] + x[f"d_out{i}"] for i in (1, 2)}
        y_meas = {i: y[i] + x[f"n{i}"] for i in (1, 2)}
        u0 = self._outer(z, out, y_meas, {i: x[f"r{i}"] for i in (1, 2)}, sample)
        u, residual, d_hat = {}, {}, {}
        for i in (1, 2):
            model = self.models[i]
            phi_f, gamma_f, c_f, d_f = self.filters[i]
            residual[i] = y_meas[i] - model.c @ z[s["m", i]]
            d_hat[i] = c_f @ z[s["f", i]] + d_f * residual[i]
            u[i] = u0[i] - d_hat[i] if self.idob_enabled else u0[i]

        def delayed(channel, lag):
            return u[channel] if lag == 0 else z[s["h", channel]][lag - 1]

        for key, e in self.elements.items():
            out[s["x", key]] = e.phi @ z[s["x", key]] \
                + _times(e.gamma_old, delayed(e.channel, e.lag + 1)) \
                + _times(e.gamma_new, delayed(e.channel, e.lag))
        for i in (1, 2):
            model = self.models[i]
            out[s["m", i]] = model.phi @ z[s["m", i]] \
                + _times(model.gamma_old, delayed(i, model.lag + 1)) \
                + _times(model.gamma_new, delayed(i, model.lag))
            phi_f, gamma_f, _, _ = self.filters[i]
            out[s["f", i]] = phi_f @ z[s["f", i]] + _times(gamma_f, residual[i])
        for j in (1, 2):
            history = z[s["h", j]]
            out[s["h", j]] = np.concatenate(([u[j]], history[:-1]))
        signals = np.array(np.broadcast_arrays(y[1], y[2], u[1], u[2], u0[1], u0[2], d_hat[1],
                                               d_hat[2]), float)
        return out, signals

    def step_matrix(self, sample: bool) -> np.ndarray:
        """``Phi``: the one-step transition matrix (the step of every unit state at once)."""
        return self._evaluate(np.eye(self.size), np.zeros(len(EXOGENOUS)), sample)[0]

    def matrices(self, sample: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(Phi, Gamma, C, D)`` of one step: ``z' = Phi z + Gamma w``, ``s = C z + D w``."""
        n = self.size
        unit = np.eye(n + len(EXOGENOUS))
        state, signals = self._evaluate(unit[:n], unit[n:], sample)
        return state[:, :n], state[:, n:], signals[:, :n], signals[:, n:]

    def monodromy(self) -> np.ndarray:
        """Transition over one period of the outer loop (one step without an outer state)."""
        if self.period is None:
            return self.step_matrix(False)
        held = self.step_matrix(False)
        return np.linalg.matrix_power(held, self.period - 1) @ self.step_matrix(True)

    def response(self, exogenous) -> np.ndarray:
        """The signals from the zero state for exogenous inputs given per step.

        Parameters
        ----------
        exogenous : array_like, shape (steps, 6)
            ``w`` at ``t_0, t_1, ...`` (columns :data:`EXOGENOUS`).

        Returns
        -------
        ndarray, shape (steps, 8)
            The signals of :data:`SIGNALS` at the same points (the outer
            loop samples at the steps ``k`` with ``k % period == 0``).
        """
        w = np.asarray(exogenous, float)
        if w.ndim != 2 or w.shape[1] != len(EXOGENOUS):
            raise ValueError(f"exogenous must have shape (steps, {len(EXOGENOUS)}) with the "
                             f"columns {EXOGENOUS}, got {w.shape}")
        sampled, held = self.matrices(True), self.matrices(False)
        z, out = np.zeros(self.size), np.empty((len(w), len(SIGNALS)))
        for k, w_k in enumerate(w):
            phi, gamma, c, d = sampled if self.period is not None and k % self.period == 0 \
                else held
            out[k] = c @ z + d @ w_k
            z = phi @ z + gamma @ w_k
        return out


def _times(gain: np.ndarray, value) -> np.ndarray:
    """``gain * value`` for a scalar ``value``, one column per entry of a vector ``value``."""
    return np.multiply.outer(gain, value)


def transition_radius(model: SampledLoop) -> float:
    """Largest eigenvalue magnitude of ``model``'s period transition: < 1 means stable."""
    return float(np.max(np.abs(np.linalg.eigvals(model.monodromy()))))


def alpha_boundary(radius: Callable[[float], float], bracket=(0.5, 100.0),
                   tolerance: float = 1e-3) -> float:
    """The alpha (both loops) below which ``radius(alpha) >= 1``.

    Bisection on ``radius = 1`` in ``bracket`` to a relative ``tolerance``;
    assumes stability above the bound (checked at the bracket's ends).

    Raises
    ------
    ValueError
        If the loop is stable at the lower end or unstable at the upper end.
    """
    lo, hi = bracket
    if radius(lo) < 1.0:
        raise ValueError(f"the loop is already stable at alpha = {lo}")
    if radius(hi) >= 1.0:
        raise ValueError(f"the loop is unstable even at alpha = {hi}")
    return boundary(lambda a: radius(a) >= 1.0, lo, hi, tolerance)
