"""Delayed LTI blocks solved exactly for piecewise-constant inputs (DESIGN section 3).

A block is ``G(s) = N(s)/D(s) * exp(-delay*s)`` with ``deg N <= deg D``,
realised in controllable canonical form ``(A, B, C, D)``. Its input is
piecewise constant with arbitrary switch times; the delayed input switches
at those times plus ``delay``. Over an interval of length ``tau`` with a
constant delayed input ``v`` the state moves exactly as

    [x; v] <- expm([[A, B], [0, 0]] * tau) [x; v]

which is valid for singular ``A``. A step crosses every delayed switch that
falls inside it. The matrix exponentials are cached per block by interval
length; lengths are rounded to 45 significant bits (relative 3e-14) so that
intervals which differ only by floating-point noise share one entry. The
end time of every step is the caller's, so the rounding never accumulates
into the time axis.

Work bound (:mod:`.work`): the queue holds at most ``MAX_PENDING`` delayed
switches (an input write or step that would queue one more is refused), and
a matrix exponential needing more than ``MAX_SQUARINGS`` squarings is
refused, so one step crosses at most ``MAX_PENDING + 1`` switches with at
most one bounded exponential each. The block counts its intervals and
exponentials on its :class:`~.work.WorkMeter`.

Only the standard library and numpy are used: FMUs run this module.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .expm import expm
from .realisation import realise, strip_leading_zeros
from .state import entries, finite, finite_list
from .work import COST, MAX_PENDING, MAX_SQUARINGS, WorkMeter

__all__ = [
    "expm",
    "strip_leading_zeros",
    "realise",
    "DelayedLTI",
    "switch_tolerance",
]

def switch_tolerance(t: float) -> float:
    """Distance below which a delayed switch counts as falling on ``t``.

    Switch times are sums such as ``t_j + delay`` and communication points
    are ``t_start + k*H``; both carry round-off of a few ulps of ``t``.
    A switch closer than this to a communication point is applied at that
    point, so no interval shorter than round-off is ever integrated.
    """
    return 1e-12 * max(1.0, abs(t))


def _cache_key(tau: float) -> float:
    mantissa, exponent = math.frexp(tau)
    return math.ldexp(round(mantissa * 2.0**45), exponent - 45)


class DelayedLTI:
    """SISO ``num/den * exp(-delay*s)`` under piecewise-constant input.

    Parameters
    ----------
    num, den : sequence of float
        Proper rational part, highest power first.
    delay : float, optional
        Input delay in seconds (>= 0).
    work : WorkMeter, optional
        Where the block counts its work (its own meter by default).

    Raises
    ------
    ValueError
        If the delay is negative or not finite, or the function realises
        into non-finite coefficients or a non-finite matrix exponential
        (e.g. a time constant so small that its reciprocal overflows).

    Notes
    -----
    Usage per communication step ``[t, t + h]``: ``set_input(u, t)`` when
    the input takes a new value at ``t``, read ``output()`` (or
    ``peek_output(u)`` before committing ``u``), then ``advance(t, t + h)``.
    A caller that must be able to refuse a step uses ``stepped(u, t, t + h)``,
    which computes the state at ``t + h`` without changing anything, and
    ``commit`` of its result. The block starts relaxed: zero state and zero
    (delayed) input.
    """

    def __init__(self, num, den, delay: float = 0.0, work: WorkMeter | None = None):
        self.work = WorkMeter() if work is None else work
        delay = float(delay)
        if not math.isfinite(delay) or delay < 0.0:
            raise ValueError(f"delay must be finite and >= 0, got {delay}")
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            self.A, self.B, self.C, self.D = realise(num, den)   # checked just below
        if not (np.all(np.isfinite(self.A)) and np.all(np.isfinite(self.B))
                and np.all(np.isfinite(self.C)) and math.isfinite(self.D)):
            raise ValueError("the transfer function realises into non-finite state-space "
                             "coefficients (a coefficient ratio overflows)")
        self.delay = delay
        self.n_states = self.A.shape[0]
        n = self.n_states
        self._augmented = np.zeros((n + 1, n + 1))
        self._augmented[:n, :n] = self.A
        self._augmented[:n, n] = self.B
        # interval length -> (Phi, Gamma); keyed by the rounded length, with
        # the exact lengths seen so far as a shortcut to their entries
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._seen: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        if n:
            self._transition(1.0)       # refuses a non-finite exponential now
        self.reset()

    def fresh(self) -> "DelayedLTI":
        """A relaxed block of the same function and work meter, without realising it again.

        The realisation and the matrix exponentials are shared: they are pure
        functions of the transfer function (and the interval length).
        """
        new = object.__new__(DelayedLTI)
        new.__dict__.update({k: v for k, v in self.__dict__.items()
                             if k not in ("x", "v", "last_input", "pending")})
        new.reset()
        return new

    # -- state -------------------------------------------------------------
    def reset(self) -> None:
        """Return to the relaxed state (zero state, zero input, no queue)."""
        self.x = np.zeros(self.n_states)
        self.v = 0.0          # delayed input acting on the state now
        self.last_input = 0.0  # most recent undelayed input value
        self.pending: deque[tuple[float, float]] = deque()

    def to_state(self) -> dict:
        """Everything needed to resume exactly, as plain Python values."""
        return {"x": [float(value) for value in self.x], "v": self.v,
                "last_input": self.last_input,
                "pending": [[s, u] for s, u in self.pending]}

    def from_state(self, state: dict, where: str = "block", time: float | None = None) -> None:
        """Restore a state produced by :meth:`to_state` (copied, not shared).

        It checks what stepping relies on, so that an accepted state steps,
        saves and loads again: at most ``MAX_PENDING`` switch times,
        non-decreasing and (given the caller's ``time``) in ``(time, time +
        delay]``, and ``last_input`` the last pending switch's value, else
        ``v``; as native ``lti_load`` does, in the same order and words.

        Raises
        ------
        ValueError
            Naming the entry (``where.x[1]``) that is missing, mistyped, not
            finite or against those rules; nothing changes then.
        """
        state = entries(state, ("x", "v", "last_input", "pending"), where)
        x = np.array(finite_list(state["x"], f"{where}.x", self.n_states))
        v = finite(state["v"], f"{where}.v")
        last_input = finite(state["last_input"], f"{where}.last_input")
        if not isinstance(state["pending"], list) or len(state["pending"]) > MAX_PENDING:
            raise ValueError(f"state {where}.pending must be a list of at most "
                             f"{MAX_PENDING} switches")
        pending = deque()
        for k, entry in enumerate(state["pending"]):
            switch_time, value = finite_list(entry, f"{where}.pending[{k}]", 2)
            if pending and switch_time < pending[-1][0]:
                raise ValueError(f"state {where}.pending: switch times must not decrease")
            if time is not None and not time < switch_time <= time + self.delay:
                raise ValueError(f"state {where}.pending[{k}][0] = {switch_time} is outside "
                                 f"(time, time + delay] = ({time}, {time + self.delay}]")
            pending.append((switch_time, value))
        if pending and last_input != pending[-1][1]:
            raise ValueError(f"state {where}.last_input = {last_input} must be the last "
                             f"pending switch's value {pending[-1][1]}")
        if not pending and last_input != v:
            raise ValueError(f"state {where}.last_input = {last_input} must be v = {v} "
                             f"(no switch is pending)")
        self.x, self.v, self.last_input, self.pending = x, v, last_input, pending

    # -- signals -----------------------------------------------------------
    def set_input(self, u: float, t: float) -> None:
        """The undelayed input takes the value ``u`` from time ``t`` on.

        Raises
        ------
        ValueError
            If ``u`` is NaN or infinite (it would poison the state for good).
        """
        u = _finite_input(u)
        if u == self.last_input:
            return
        if self.delay != 0.0:
            self._check_room(u, t)
        self.last_input = u
        if self.delay == 0.0:
            self.v = u
        else:
            self.pending.append((t + self.delay, u))

    def _check_room(self, u: float, t: float) -> None:
        if len(self.pending) >= MAX_PENDING:   # stepped: the queue after the step is full
            raise ValueError(f"the input {u} at t = {t} would be delayed switch number "
                             f"{MAX_PENDING + 1} in the queue of this block (limit "
                             f"{MAX_PENDING}: the delay {self.delay} s spans too many "
                             f"input changes; use a longer step)")

    def output(self) -> float:
        """``y = C x + D v`` at the current time."""
        return float(self.C @ self.x) + self.D * self.v if self.n_states \
            else self.D * self.v

    def peek_output(self, u: float) -> float:
        """Output if the undelayed input took the value ``u`` now.

        Differs from :meth:`output` only for a delay-free block with direct
        feedthrough; nothing is committed.
        """
        v = float(u) if self.delay == 0.0 else self.v
        return (float(self.C @ self.x) if self.n_states else 0.0) + self.D * v

    def advance(self, t_from: float, t_to: float) -> None:
        """Propagate exactly from ``t_from`` to ``t_to``.

        Delayed switches inside the interval are crossed; a switch within
        :func:`switch_tolerance` of ``t_to`` is applied at ``t_to`` so that
        ``output()`` at ``t_to`` already sees it.

        Raises
        ------
        ValueError
            If the state would become non-finite; nothing changes then.
        """
        self.commit(self._advanced(self.v, None, self.last_input, t_from, t_to))

    def stepped(self, u: float, t_from: float, t_to: float) -> tuple:
        """The block at ``t_to`` if its input takes the value ``u`` at ``t_from``.

        Nothing changes: :meth:`commit` applies the result, so a caller
        stepping several blocks can refuse the whole step.

        Returns
        -------
        tuple
            For :meth:`commit`; its last item is the output at ``t_to``.

        Raises
        ------
        ValueError
            If ``u`` or the state at ``t_to`` is not finite.
        """
        u = _finite_input(u)
        v, appended = self.v, None
        if u != self.last_input:
            if self.delay == 0.0:
                v = u
            else:
                appended = (t_from + self.delay, u)
        return self._advanced(v, appended, u, t_from, t_to)

    def commit(self, stepped: tuple) -> None:
        """Apply a result of :meth:`stepped`."""
        x, v, last_input, used, appended, _ = stepped
        pending = self.pending
        if appended is not None:
            pending.append(appended)
        for _ in range(used):
            pending.popleft()
        self.x, self.v, self.last_input = x, v, last_input

    def _advanced(self, v: float, appended, last_input: float, t_from: float,
                  t_to: float) -> tuple:
        tol = switch_tolerance(t_to)
        t, x = t_from, self.x
        pending = self.pending
        queued = len(pending)
        total = queued + (appended is not None)
        used = intervals = 0
        while used < total:
            switch_time, value = pending[used] if used < queued else appended
            if switch_time >= t_to - tol:
                break
            if switch_time > t + tol:
                x = self._propagated(x, v, switch_time - t)
                t = switch_time
                intervals += 1
            v = value
            used += 1
        if t_to - t > tol:
            x = self._propagated(x, v, t_to - t)
            intervals += 1
        self.work.units += _INTERVAL * intervals
        if appended is not None and total - used > MAX_PENDING:
            self._check_room(appended[1], t_from)
        while used < total:
            switch_time, value = pending[used] if used < queued else appended
            if switch_time > t_to + tol:
                break
            v = value
            used += 1
        y = (float(self.C @ x) if self.n_states else 0.0) + self.D * v
        if y - y != 0.0:
            raise ValueError(f"the state at t = {t_to} is not finite (the input "
                             f"{last_input} overflows it)")
        return x, v, last_input, used, appended, y

    def _propagated(self, x: np.ndarray, v: float, tau: float) -> np.ndarray:
        if not self.n_states:
            return x
        phi, gamma = self._transition(tau)
        return phi @ x + gamma * v      # an overflow here is refused by _advanced

    def _transition(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        entry = self._seen.get(tau)
        if entry is None:
            key = _cache_key(tau)
            entry = self._cache.get(key)
            if entry is None:
                with np.errstate(over="ignore", invalid="ignore"):
                    scaled = self._augmented * key
                    try:
                        exp = expm(scaled, MAX_SQUARINGS, self.work) \
                            if np.all(np.isfinite(scaled)) else scaled
                    except ValueError as error:
                        raise ValueError(f"over {tau} s: {error} (a step this long for "
                                         f"time constants this short)") from None
                if not np.all(np.isfinite(exp)):
                    raise ValueError(f"the matrix exponential over {tau} s is not finite")
                if len(self._cache) >= 256:
                    self._cache.clear()
                n = self.n_states
                entry = (exp[:n, :n].copy(), exp[:n, n].copy())
                self._cache[key] = entry
            if len(self._seen) >= 1024:
                self._seen.clear()
            self._seen[tau] = entry
        return entry


_INTERVAL = COST["interval"]


def _finite_input(u) -> float:
    u = float(u)
    if u - u != 0.0:
        raise ValueError(f"DelayedLTI: input must be finite, got {u}")
    return u
