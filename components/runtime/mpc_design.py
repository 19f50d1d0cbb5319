"""MPC design (pure): the exact sampled step response of the 2x2 model and the DMC gain.

``S(l)`` is the 2x2 step response of the model at ``l*T`` for a step held
from a sample instant (each element's delay need not be a multiple of T),
kept until every element has settled to 1e-12 of its gain; the dynamic
matrix and the unconstrained first-move gain follow DESIGN 6b. The runtime
block is :mod:`components.runtime.mpc`. Standard library and numpy only.

Work bound (:mod:`.work`): the settling horizon ``N`` is found from an
analytic bound before anything is stepped (section 5's closed form, or for an element
in coefficient form :func:`rational_settling_samples`) and refused beyond
``MAX_SETTLE`` samples; each response is the exact primitive up to the
delayed step, then the held recursion ``x <- Phi x + Gamma`` in chunks of
about sqrt(N) samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .expm import expm
from .lti import DelayedLTI
from .plant import (ELEMENTS, NOMINAL, ElementParameters, RationalElement,
                    describe_element, element_transfer_function)
from .work import MAX_CONTROL_HORIZON, MAX_HORIZON, MAX_SETTLE, MAX_SQUARINGS, WorkMeter

__all__ = ["SETTLE_TOLERANCE", "MAX_HORIZON", "MAX_CONTROL_HORIZON", "MAX_SETTLE", "NO_LIMIT",
           "settling_samples", "rational_settling_samples", "step_response", "dynamic_matrix",
           "mpc_gain", "MpcDesign", "design_mpc"]

#: relative distance from the gain at which an element counts as settled
SETTLE_TOLERANCE = 1e-12
# MAX_HORIZON (Np <= 500 samples: 2500 s at T = 5, four times the slowest settling time),
# MAX_CONTROL_HORIZON (Nc <= 100) and MAX_SETTLE (20000 samples) live in .work
#: limits at or beyond this magnitude are no limits (FMI start values are finite)
NO_LIMIT = 1e10
_QP_INFINITY = 1e30          # daqp's infinite bound


def settling_samples(p: ElementParameters, sample_time: float,
                     tolerance: float = SETTLE_TOLERANCE, work: WorkMeter | None = None) -> int:
    """First sample ``N`` with ``|s(l T) - K| <= tolerance |K|`` for all ``l >= N``.

    From the bound ``B`` of the module docstring, for a validated element
    ``p`` and ``T = sample_time > 0``; ``ValueError`` beyond :data:`MAX_SETTLE`. An
    element in coefficient form takes :func:`rational_settling_samples` (``work`` counts
    its matrix work).
    """
    if isinstance(p, RationalElement):
        return rational_settling_samples(p, sample_time, tolerance, work)
    lag = max(p.T1, p.T2)
    tau = 0.0
    if p.K != 0.0 and lag > 0.0:
        c = abs(lag - p.zero) / lag
        if not math.isfinite(c):
            raise ValueError(f"zero = {p.zero} over the lag {lag} overflows")

        def settled(u):             # log B(u * lag) <= log tolerance, without overflow
            cu = c * u
            log_b = math.log1p(cu) if cu < 1e300 else math.log(c) + math.log(u)
            return log_b - u <= math.log(tolerance)
        lo = hi = 2.0
        while not settled(hi):      # log(1 + c u) <= 710 + log(1 + u): hi stays below 2048
            lo, hi = hi, 2.0 * hi
        for _ in range(60):         # bisection, keeping B(hi) <= tolerance
            lo, hi = (lo, (lo + hi) / 2) if settled((lo + hi) / 2) else ((lo + hi) / 2, hi)
        tau = hi * lag
    samples = (p.delay + tau) / sample_time
    if not samples < MAX_SETTLE:
        raise _too_slow(p.delay + tau, sample_time)
    return math.floor(samples) + 1


def _too_slow(seconds: float, sample_time: float, bound: bool = False) -> ValueError:
    """The refusal of a model beyond :data:`MAX_SETTLE` (``bound``: by the realisation's
    bound, which may exceed the model's true settling time)."""
    what = "the bound on the model's settling time reaches" if bound else \
        "the model settles only after"
    return ValueError(f"{what} {seconds:.6g} s: it needs a step-response horizon of more "
                      f"than {MAX_SETTLE} samples at sample_time = {sample_time} s (limit "
                      f"{MAX_SETTLE})")


#: squarings of ``Phi`` that :func:`rational_settling_samples` tries: L = 2^k < 2 MAX_SETTLE
MAX_DOUBLINGS = MAX_SETTLE.bit_length()


def rational_settling_samples(p: RationalElement, sample_time: float,
                              tolerance: float = SETTLE_TOLERANCE,
                              work: WorkMeter | None = None) -> int:
    """A sample ``N`` after which the step response of ``p`` stays within ``tolerance``
    of its gain: an upper bound, found before anything is stepped.

    For ``t >= delay`` the held unit step leaves ``x(t) - x_inf = -exp(A (t - delay))
    x_inf`` (``x_inf = -A^-1 B``), so at the samples ``l >= l_d = ceil(delay / T)``
    ``|s(lT) - K| <= |C| |Phi^(l - l_d)| |e0|`` with ``Phi = exp(A T)`` and ``e0 =
    exp(A (l_d T - delay)) x_inf`` (spectral norms, each bounded by the Frobenius norm
    computed). Squaring ``Phi`` until ``rho = |Phi^L|_F <= 1/2`` (``L = 2^k``) bounds
    ``|Phi^(qL + r)|`` by ``M rho^q``, where ``M``, the product of ``max(1,
    |Phi^(2^j)|_F)`` for ``j < k``, bounds every ``|Phi^r|``, ``r < L`` (write ``r`` in
    binary). ``N = l_d + q L`` with the smallest ``q`` that brings the bound to
    ``tolerance`` times the scale ``|K|`` (``|C| |x_inf|`` for an element of gain 0); if
    ``Phi^L`` underflows to 0, ``q = 1`` does. ``work`` counts the two exponentials, the
    squarings and the elimination.

    Raises
    ------
    ValueError
        Where the bound needs more than :data:`MAX_SETTLE` samples (or the squarings run
        out), the exponentials fail, or the scale underflows (the native block: mpc.c).
    """
    if not p.delay / sample_time < MAX_SETTLE:
        raise _too_slow(p.delay, sample_time)
    block = DelayedLTI(*element_transfer_function(p))
    first, n = math.ceil(p.delay / sample_time), block.n_states
    c_norm = float(np.linalg.norm(block.C)) if n else 0.0
    if c_norm == 0.0:                                   # settled once the delay is over
        samples = math.floor(p.delay / sample_time) + 1
        if not samples < MAX_SETTLE:
            raise _too_slow(samples * sample_time, sample_time)
        return samples
    x_inf = -np.linalg.solve(block.A, block.B)
    gain = p.num[-1] / p.den[-1]               # N(0) / D(0): exactly 0 where N(0) = 0
    scale = abs(gain) if gain != 0.0 else c_norm * float(np.linalg.norm(x_inf))
    if not tolerance * scale > 0.0:
        raise ValueError(f"the gain {gain} is too small to settle within {tolerance} of it")
    try:
        phi = expm(block.A * sample_time, MAX_SQUARINGS, work)
        e0 = expm(block.A * (first * sample_time - p.delay), MAX_SQUARINGS, work) @ x_inf
    except ValueError as error:
        raise ValueError(f"the settling bound: {error}") from None
    if work is not None:
        work.add("multiply_add", n ** 3)               # the elimination
    log_m, power, doublings = 0.0, phi, 0
    rho = float(np.linalg.norm(power))
    while not rho <= 0.5:
        doublings += 1
        if doublings > MAX_DOUBLINGS or not math.isfinite(rho):
            raise _too_slow(2 ** MAX_DOUBLINGS * sample_time, sample_time, bound=True)
        log_m += math.log(max(1.0, rho))
        power = power @ power
        if work is not None:
            work.add("multiply_add", n ** 3)
        rho = float(np.linalg.norm(power))
    bound = c_norm * float(np.linalg.norm(e0))
    excess = (math.log(bound) if bound > 0.0 else -math.inf) + log_m - \
        math.log(tolerance * scale)
    if excess <= 0.0:
        blocks = 0
    else:
        blocks = math.ceil(excess / -math.log(rho)) if rho > 0.0 else 1
    samples = first + blocks * 2 ** doublings
    if not samples < MAX_SETTLE:
        raise _too_slow(samples * sample_time, sample_time, bound=True)
    return samples


def step_response(p: ElementParameters, sample_time: float, count: int,
                  work: WorkMeter | None = None) -> np.ndarray:
    """``s(l T)``, ``l = 0..count``: unit step at ``t = 0``, held, exact.

    The delayed LTI primitive steps until the delayed step has acted (the
    samples before it are exactly zero); from there the input is held, and
    ``x(l+1) = Phi x(l) + Gamma`` (the primitive's own ``Phi, Gamma`` over
    ``T``) runs in about ``sqrt(count)`` chunks of as many samples. ``count`` is bounded by the caller
    (``settle + Np``); ``work`` counts the samples.

    Raises
    ------
    ValueError
        If the element realises into non-finite numbers or a sample is not finite.
    """
    num, den, delay = element_transfer_function(p)
    block = DelayedLTI(num, den, delay, work)
    block.set_input(1.0, 0.0)
    out = np.zeros(count + 1)
    out[0] = block.output()
    step = max(1, math.floor(delay / sample_time) - 1)   # every sample before is 0
    while step <= count and block.pending:
        block.advance((step - 1) * sample_time, step * sample_time)
        out[step] = block.output()
        step += 1
    if step <= count:
        out[step:] = _held(block, sample_time, block.x, count - step + 1)
    if work is not None:
        work.add("response_sample", count)
    if not np.all(np.isfinite(out)):
        raise ValueError(f"the step response is not finite (it overflows after "
                         f"{int(np.argmin(np.isfinite(out)))} samples)")
    return out


def _held(block: DelayedLTI, sample_time: float, x0: np.ndarray, steps: int) -> np.ndarray:
    """The outputs after 1..``steps`` more samples of the held input ``block.v``."""
    v, n = block.v, block.n_states
    if n == 0:
        return np.full(steps, block.D * v)
    phi, gamma = block._transition(sample_time)
    chunk = math.isqrt(steps - 1) + 1          # about sqrt(steps) chunks of sqrt(steps)
    powers, offsets = np.empty((chunk, n, n)), np.empty((chunk, n))
    power, offset = np.eye(n), np.zeros(n)
    with np.errstate(over="ignore", invalid="ignore"):
        for j in range(chunk):          # Phi^(j+1) and the state after j+1 samples from 0
            power, offset = phi @ power, phi @ offset + gamma * v
            powers[j], offsets[j] = power, offset
        states = np.empty((steps, n))
        x = x0
        for k in range(0, steps, chunk):
            m = min(chunk, steps - k)
            states[k:k + m] = powers[:m] @ x + offsets[:m]
            x = states[k + m - 1]
        return states @ block.C + block.D * v


def dynamic_matrix(S: np.ndarray, Np: int, Nc: int) -> np.ndarray:
    """``A`` (2Np x 2Nc): block ``(j, m)`` is ``S(j - m)`` for ``j > m``, else 0.

    Rows ``y1(k+1), y2(k+1), y1(k+2) ...``, columns ``du1(k), du2(k), du1(k+1) ...``.
    """
    lags = np.arange(1, Np + 1)[:, None] - np.arange(Nc)[None, :]
    blocks = np.where((lags >= 1)[:, :, None, None], S[np.maximum(lags, 0)], 0.0)
    return blocks.transpose(0, 2, 1, 3).reshape(2 * Np, 2 * Nc)


def mpc_gain(A: np.ndarray, wy, wu) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(H, A'WY, K_mpc)``: ``H = A'WY A + WU`` and the first two rows of ``H^{-1} A'WY``.

    ``ValueError`` if ``H`` is not finite or singular: its Cholesky factorisation
    fails or a pivot is below ``1e-12`` of the largest diagonal entry.
    """
    Np, Nc = A.shape[0] // 2, A.shape[1] // 2
    with np.errstate(over="ignore", invalid="ignore"):
        weighted = A.T * np.tile(np.asarray(wy, float), Np)
        H = weighted @ A + np.diag(np.tile(np.asarray(wu, float), Nc))
        H = 0.5 * (H + H.T)
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(weighted))):
        raise ValueError(f"wy1 = {wy[0]}, wy2 = {wy[1]}, wu1 = {wu[0]}, wu2 = {wu[1]} and "
                         f"the step responses (up to {np.max(np.abs(A)):.3g}) make "
                         f"A'WY A + WU non-finite")
    try:
        pivots = np.diag(np.linalg.cholesky(H)) ** 2
    except np.linalg.LinAlgError:
        pivots = np.zeros(1)
    if not pivots.min() > 1e-12 * np.max(np.diag(H)):
        raise ValueError("the MPC problem is singular (A'WY A + WU is not positive definite): "
                         "make wu1, wu2 > 0 or lower Nc (late moves must reach the horizon)")
    first = np.linalg.solve(H, np.eye(2 * Nc, 2))          # H symmetric: rows of H^{-1}
    return H, weighted, first.T @ weighted


@dataclass(frozen=True)
class MpcDesign:
    """A validated DMC design.

    Attributes
    ----------
    sample_time, Np, Nc, wy, wu, elements
        ``T`` in s, the horizons in samples, the diagonals of ``WY`` and
        ``WU``, the model ``g11 ... g22``.
    settle : int
        ``N``: the past moves that act on the prediction.
    S : ndarray, shape (settle + Np + 1, 2, 2)
        ``S(l)``, ``l = 0 .. settle + Np``.
    A, H, weighted, gain : ndarray
        Dynamic matrix, ``A'WY A + WU``, ``A'WY`` and ``K_mpc`` (2 x 2Np), the
        first two rows of ``H^{-1} A'WY``.
    """

    sample_time: float
    Np: int
    Nc: int
    wy: tuple
    wu: tuple
    elements: dict
    settle: int
    S: np.ndarray
    A: np.ndarray
    H: np.ndarray
    weighted: np.ndarray
    gain: np.ndarray


def design_mpc(elements=None, sample_time: float = 5.0, Np: int = 60, Nc: int = 20,
               wy=(2.0, 2.0), wu=(4.0, 4.0), work: WorkMeter | None = None) -> MpcDesign:
    """Validate the parameters and build the model, horizon and gain.

    The settling horizon is bounded before anything is stepped (at most
    ``4 (MAX_SETTLE + MAX_HORIZON + 1)`` samples, 16 ms of work); ``work``
    counts the samples.

    Raises
    ------
    ValueError
        Naming the parameter: ``sample_time <= 0``, ``Np``/``Nc`` outside
        ``[1, MAX_HORIZON]``, ``Nc > Np``, a negative weight, a model element
        against :meth:`ElementParameters.validate` or :meth:`RationalElement.validate`
        or realising into non-finite numbers, a model too slow for :data:`MAX_SETTLE`
        (by its settling bound), a singular problem.
    """
    elements = dict(NOMINAL if elements is None else elements)
    if not (math.isfinite(sample_time) and sample_time > 0.0):
        raise ValueError(f"sample_time must be finite and > 0 (the model's sampling "
                         f"period), got {sample_time}")
    for name, value, limit in (("Np", Np, MAX_HORIZON), ("Nc", Nc, MAX_CONTROL_HORIZON)):
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= limit:
            raise ValueError(f"{name} must be an integer in [1, {limit}], got {value!r}")
    if Nc > Np:
        raise ValueError(f"Nc = {Nc} must be <= Np = {Np}")
    for name, value in zip(("wy1", "wy2", "wu1", "wu2"), tuple(wy) + tuple(wu)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0, got {value}")
    settle = 1
    for name in ELEMENTS:
        elements[name].validate(name)
        try:
            settle = max(settle, settling_samples(elements[name], sample_time, work=work))
        except ValueError as error:
            raise ValueError(f"{name}: {error}") from None
    S = _responses(elements, sample_time, settle + Np, work)
    A = dynamic_matrix(S, Np, Nc)
    try:
        H, weighted, gain = mpc_gain(A, wy, wu)
    except ValueError as error:
        if "non-finite" not in str(error):
            raise
        largest = ELEMENTS[int(np.argmax(np.max(np.abs(S[:Np + 1]), axis=0)))]
        raise ValueError(f"{error} (the largest step response is {largest}'s)") from None
    return MpcDesign(float(sample_time), Np, Nc, tuple(map(float, wy)), tuple(map(float, wu)),
                     elements, settle, S, A, H, weighted, gain)


def _responses(elements: dict, sample_time: float, count: int, work) -> np.ndarray:
    """``S(l)``, ``l = 0..count`` (shape ``(count + 1, 2, 2)``); ``ValueError`` names the element."""
    S = np.empty((count + 1, 2, 2))
    for i in range(2):
        for j in range(2):
            name, p = f"g{i + 1}{j + 1}", elements[f"g{i + 1}{j + 1}"]
            try:
                S[:, i, j] = step_response(p, sample_time, count, work)
            except ValueError as error:
                raise ValueError(f"{describe_element(name, p)}: {error}") from None
    return S
