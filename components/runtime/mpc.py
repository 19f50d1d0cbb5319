"""MpcPrefilter: the 2x2 DMC outer loop of the IDOB-MPC scheme (DESIGN section 6b).

Model. Element ``g_ij = K (zero s + 1) e^{-delay s} / ((T1 s + 1)(T2 s + 1))``
(the nominal plant by default), or any stable ``N(s) e^{-delay s} / D(s)`` in DESIGN 13's
coefficient form (``g11_num[1..9]``, ``g11_den[1..9]``; the plant's rule,
:func:`~components.runtime.plant.elements_from_values`). ``S(l)`` is the 2x2 response at ``t = l T`` to
unit steps applied at ``t = 0`` and held, computed with the exact delayed LTI
primitive (DESIGN 3), so a delay that is not a multiple of ``T`` is exact too.

Settling. With ``T1 >= T2`` the larger lag and ``tau = t - delay``,
``(e^{-tau/T1} - e^{-tau/T2})/(T1 - T2) = (tau/xi^2) e^{-tau/xi}`` for some
``xi`` in ``[T2, T1]``, increasing in ``xi`` once ``tau >= 2 xi``; hence, for
``tau >= 2 T1`` (also when ``T1 = T2`` or ``T2 = 0``), where ``B`` decreases,
``|s(t) - K| <= |K| B(tau)``, ``B(tau) = (1 + |T1 - zero| tau/T1^2) e^{-tau/T1}``.
``N`` is the first sample after ``delay + tau*``, ``B(tau*) <= 1e-12``, of the
slowest element: every ``S(l)``, ``l >= N``, is within ``1e-12 |K|`` of the
gain, so the moves ``du(k-1) ... du(k-N)`` (a ring buffer: the state) suffice. An
element in coefficient form takes the bound on its realisation instead
(:func:`~components.runtime.mpc_design.rational_settling_samples`).

Prediction at sample ``k`` (``j = 1..Np``, ``du(k+m) = 0`` for ``m >= Nc``)::

    yhat(k+j) = y(k) + sum_{l=1..N} (S(j+l) - S(l)) du(k-l) + sum_{m=0..j-1} S(j-m) du(k+m)

Stacked over ``j`` (``y1, y2`` per sample) ``Yhat = Y0 + A dU`` with the
dynamic matrix blocks ``A[j, m] = S(j - m)`` for ``j > m``. With ``r`` held,
``J = (R - Yhat)' WY (R - Yhat) + dU' WU dU`` is minimised by

    dU = (A' WY A + WU)^{-1} A' WY (R - Y0),

the first two rows of that matrix being the gain ``K_mpc``. ``u0(k) = u0(k-1)
+ du(k)`` is held between samples (sampling of DESIGN 2; ``u0`` starts at 0;
the model has the moves at the instants ``l T``, as they are when ``H``
divides ``T``). State: ``u0``, the ring buffer of the realised moves
``u0(k) - u0(k-1)``, the sample clock, the limits. Only the limits are
tunable (the weights and the model fix the factorised problem). When one
of ``u_min u_max du_max`` is a limit (``|value| < 1e10``) the moves solve the
QP ``min J`` subject to ``|du| <= du_max`` and ``u_min <= u0(k-1) + sum du
<= u_max`` with the solver ``daqp`` (imported only then); a bound that the
rate limit cannot reach at move ``m`` is relaxed to ``u0(k-1) +- (m+1)
du_max`` (the fastest way back), so the QP is always feasible and unchanged
when it was. Standard library and numpy only (daqp for limits).
"""

from __future__ import annotations

import importlib
import math

import numpy as np

from .interface import Block, Interface, Parameter, Port, checked_limits
from .mpc_design import (_QP_INFINITY, MAX_CONTROL_HORIZON, MAX_HORIZON, MAX_SETTLE,
                         NO_LIMIT,
                         SETTLE_TOLERANCE, MpcDesign, design_mpc, dynamic_matrix, mpc_gain,
                         settling_samples, step_response)
from .coefficients import coefficient_parameters
from .plant import ELEMENTS, NOMINAL, elements_from_values
from .plant import FIELDS as _FIELDS
from .plant import INTERFACE as PLANT_INTERFACE
from .sampling import SampleClock
from .state import entries, finite, finite_list
from .work import MAX_QP_ITERATIONS, WorkMeter

__all__ = ["SETTLE_TOLERANCE", "MAX_HORIZON", "MAX_SETTLE", "NO_LIMIT", "settling_samples",
           "step_response", "dynamic_matrix", "mpc_gain", "MpcDesign", "design_mpc", "Mpc",
           "INTERFACE"]

_PARAMETERS = (
    Parameter("sample_time", 5.0, "sample time T in s (> 0: the model is sampled with it)"),
    Parameter("Np", 60, "prediction horizon in samples", minimum=1, maximum=MAX_HORIZON),
    Parameter("Nc", 20, "control horizon in samples (<= Np)", minimum=1,
              maximum=MAX_CONTROL_HORIZON),
    Parameter("wy1", 2.0, "weight of the y1 prediction error (WY)"),
    Parameter("wy2", 2.0, "weight of the y2 prediction error (WY)"),
    Parameter("wu1", 4.0, "weight of the u01 moves (WU)"),
    Parameter("wu2", 4.0, "weight of the u02 moves (WU)"),
    Parameter("u_min", -NO_LIMIT, "lower limit of u01, u02 (<= -1e10: none)", tunable=True),
    Parameter("u_max", NO_LIMIT, "upper limit of u01, u02 (>= 1e10: none)", tunable=True),
    Parameter("du_max", NO_LIMIT, "limit of |u0(k) - u0(k-1)| (>= 1e10: none)", tunable=True),
) + tuple(Parameter(f"{name}_{f}", float(getattr(NOMINAL[name], f)),
                "model " + PLANT_INTERFACE.parameter(f"{name}_{f}").description)
          for name in ELEMENTS for f in _FIELDS) + sum(
    (coefficient_parameters(name, f"model {name} N(s) exp(-{name}_delay s)/D(s)")
     for name in ELEMENTS), ())
_INPUTS = ("r1", "r2", "y1", "y2")
_ALL = tuple(p.name for p in _PARAMETERS)

INTERFACE = Interface(
    name="MpcPrefilter",
    description="2x2 DMC model predictive controller (outer loop of IDOB-MPC)",
    inputs=(Port("r1", "set point of y1"), Port("r2", "set point of y2"),
            Port("y1", "measured product particle size y1"),
            Port("y2", "measured circulating load y2")),
    outputs=(Port("u01", "control action u0 of loop 1 (fresh ore feed rate)", _INPUTS, _ALL),
             Port("u02", "control action u0 of loop 2 (dilution water flow)", _INPUTS, _ALL)),
    parameters=_PARAMETERS,
)


class Mpc(Block):
    """Sampled DMC: ``u0(k) = u0(k-1) + du(k)``, held between samples.

    Parameters
    ----------
    design : MpcDesign
    u_min, u_max, du_max : float
        Limits (tunable); magnitudes >= 1e10 are none.
    t_start : float
        Time of sample instant 0.
    work : WorkMeter, optional
        Counts the multiply-adds of the past moves and the QP iterations (:mod:`.work`).
    """

    interface = INTERFACE

    def __init__(self, design: MpcDesign, u_min: float = -NO_LIMIT, u_max: float = NO_LIMIT,
                 du_max: float = NO_LIMIT, t_start: float = 0.0, work: WorkMeter | None = None):
        self.design = design
        self.work = WorkMeter() if work is None else work
        self.t_start = float(t_start)
        self.clock = SampleClock(design.sample_time, t_start)
        self._limits = _checked(u_min, u_max, du_max)
        self._S1 = np.ascontiguousarray(design.S[1:].transpose(1, 2, 0))   # [a, b, l - 1]
        self.reset()

    @classmethod
    def from_parameters(cls, values=None, t_start: float = 0.0, work=None) -> "Mpc":
        """Build from the parameters of :data:`INTERFACE`."""
        p = INTERFACE.resolve(values)
        elements = elements_from_values(p, INTERFACE.defaults())
        design = design_mpc(elements, p["sample_time"], p["Np"], p["Nc"],
                            (p["wy1"], p["wy2"]), (p["wu1"], p["wu2"]), work)
        return cls(design, p["u_min"], p["u_max"], p["du_max"], t_start, work)

    def retune(self, values: dict) -> None:
        """Change ``u_min u_max du_max`` (the weights and the model are fixed)."""
        self._limits = _checked(*(values.get(n, v) for n, v in
                                  zip(("u_min", "u_max", "du_max"), self._limits[:3])))

    def reset(self) -> None:
        """Back to the start: no past moves, ``u0 = 0``."""
        self.clock = SampleClock(self.design.sample_time, self.t_start)
        self.time = self.t_start
        self.u0 = (0.0, 0.0)
        self._ring = np.zeros((self.design.settle, 2))
        self._head = 0

    def fresh(self) -> "Mpc":
        """The controller in its initial state, sharing the design."""
        return Mpc(self.design, *self._limits[:3], self.t_start, self.work)

    def past_moves(self) -> np.ndarray:
        """``du(k-1), du(k-2) ... du(k-N)`` (rows), the realised moves ``u0(k) - u0(k-1)``."""
        return self._ring[(self._head - np.arange(len(self._ring))) % len(self._ring)]

    def _error(self, r, y) -> np.ndarray:
        """``R - Y0`` (2Np): set point minus the prediction without future moves."""
        past, S1 = self.past_moves(), self._S1
        self.work.add("multiply_add", 4 * len(past) * self.design.Np)
        with np.errstate(over="ignore", invalid="ignore"):
            sums = np.array([[np.correlate(S1[a, b], past[:, b], "valid") for b in (0, 1)]
                             for a in (0, 1)]).sum(axis=1)  # [a, j] = sum_l S_a.(j+l) du(k-l)
            free = (sums[:, 1:] - sums[:, :1]).T
            return ((np.asarray(r) - np.asarray(y)) - free).ravel()

    def _moves(self, error, first_only: bool) -> np.ndarray:
        """The planned moves, rows ``m = 0 ..`` (only the first if ``first_only``)."""
        d, solver = self.design, self._limits[3]
        with np.errstate(over="ignore", invalid="ignore"):
            if solver is None and first_only:
                return (d.gain @ error).reshape(1, 2)
            f = -(d.weighted @ error)
        if not np.all(np.isfinite(f)):
            raise ValueError("the prediction error overflows the problem")
        if solver is None:
            return np.linalg.solve(d.H, -f).reshape(d.Nc, 2)
        lower, upper, rows, row_lower, row_upper = self._bounds()
        x, _, flag, info = solver.solve(d.H.copy(), f, rows, np.concatenate((upper, row_upper)),
                                        np.concatenate((lower, row_lower)), primal_tol=1e-12,
                                        iter_limit=MAX_QP_ITERATIONS)
        n = len(f)
        self.work.add("multiply_add", n * n * n)                 # daqp's factorisation
        self.work.add("qp_iteration", info["iterations"] * n * n)
        if flag != 1 or not np.all(np.isfinite(x)):
            reason = (f": no solution within {MAX_QP_ITERATIONS} iterations (the work bound)"
                      if info["iterations"] >= MAX_QP_ITERATIONS else "")
            raise ValueError(f"the QP solver daqp failed (exitflag {flag}){reason}")
        return np.asarray(x, float).reshape(d.Nc, 2)

    def _bounds(self) -> tuple:
        """QP bounds: on each move, and (``rows`` = cumulative sums) on ``u0 - u0(k-1)``."""
        u_min, u_max, du_max, _ = self._limits
        n = 2 * self.design.Nc
        rate = du_max if _limited(du_max) else _QP_INFINITY
        if not (_limited(u_min) or _limited(u_max)):
            return np.full(n, -rate), np.full(n, rate), np.zeros((0, n)), (), ()
        reach = np.repeat(np.arange(1.0, self.design.Nc + 1), 2) * rate
        prev = np.tile(self.u0, self.design.Nc)
        lo = u_min - prev if _limited(u_min) else np.full(n, -_QP_INFINITY)
        hi = u_max - prev if _limited(u_max) else np.full(n, _QP_INFINITY)
        rows = np.kron(np.tril(np.ones((n // 2, n // 2))), np.eye(2))
        return (np.full(n, -rate), np.full(n, rate), rows, np.minimum(lo, reach),
                np.maximum(hi, -reach))

    def _sample(self, inputs) -> tuple[float, float]:
        """``u0(k)`` for the inputs at a sample (checked finite, within the limits)."""
        try:
            du = self._moves(self._error(inputs[:2], inputs[2:]), True)[0]
        except ValueError as error:
            raise ValueError(f"MpcPrefilter: the inputs {_named(inputs)} are refused: "
                             f"{error}") from None
        u0 = np.add(self.u0, du)
        if self._limits[3] is not None:       # exactly within the bounds (daqp: 1e-12)
            lower, upper, rows, row_lower, row_upper = self._bounds()
            u0 = np.add(self.u0, np.clip(du, lower[:2], upper[:2]))
            if len(rows):
                u0 = np.clip(u0, np.add(self.u0, row_lower[:2]), np.add(self.u0, row_upper[:2]))
        if not np.all(np.isfinite(u0)):
            raise ValueError(f"MpcPrefilter: the inputs {_named(inputs)} make an output "
                             f"non-finite ({u0.tolist()})")
        return float(u0[0]), float(u0[1])

    def _bounded(self, moves) -> bool:
        """Whether the free response of ``moves`` (rows ``du``) stays finite: its bound
        ``2 max|S| sum|du|`` is (so every state a step makes, :meth:`from_state` takes)."""
        with np.errstate(over="ignore", invalid="ignore"):
            reach = 2.0 * np.abs(self._S1).max(axis=2) @ np.abs(moves).sum(axis=0)
        return bool(np.all(np.isfinite(reach)))

    def plan(self, inputs) -> tuple[np.ndarray, np.ndarray]:
        """What a sample taken now with ``inputs`` (``r1 r2 y1 y2``) plans.

        Returns
        -------
        moves : ndarray, shape (Nc, 2)
            ``du(k+m)``, ``m = 0 .. Nc-1`` (the QP's when limited).
        predicted : ndarray, shape (Np, 2)
            ``yhat(k+j)``, ``j = 1 .. Np``, for these moves.
        """
        inputs = self.interface.check_inputs(inputs)
        error = self._error(inputs[:2], inputs[2:])
        moves = self._moves(error, False)
        free = np.add(inputs[:2], -error.reshape(-1, 2))          # Y0 = R - (R - Y0)
        return moves, free + (self.design.A @ moves.ravel()).reshape(-1, 2)

    def evaluate_trusted(self, inputs) -> tuple[float, float]:
        """``(u01, u02)``: at a sample for these inputs, else the held values."""
        if not self.clock.is_due(self.time):
            return self.u0
        return self._sample(inputs)

    def do_step_trusted(self, t: float, h: float, inputs, evaluated=None) -> None:
        """Commit the sample at ``t`` (if due) and hold ``u0`` to ``t + h``.

        ``ValueError`` naming the inputs if ``u0`` is not finite, or if its move would make
        the free response overflow (a state :meth:`from_state` refuses); nothing changes then.
        """
        if self.clock.is_due(t):
            u0 = self._sample(inputs) if evaluated is None else tuple(map(float, evaluated))
            if not self._bounded(np.vstack((np.subtract(u0, self.u0), self.past_moves()[:-1]))):
                raise ValueError(f"MpcPrefilter: the inputs {_named(inputs)} make moves whose "
                                 f"free response overflows (u0 = {list(u0)})")
            try:
                next_index = self.clock.index_after(t)
            except ValueError as error:
                raise ValueError(f"MpcPrefilter: the step from t = {t} is refused: "
                                 f"{error}") from None
            self._head = (self._head + 1) % len(self._ring)
            self._ring[self._head] = (u0[0] - self.u0[0], u0[1] - self.u0[1])
            self.u0, self.clock.next_index = u0, next_index
        self.time = t + h

    def to_state(self) -> dict:
        return {"u0": list(self.u0), "past_moves": self.past_moves().tolist(),
                "time": self.time, "clock": self.clock.to_state(),
                "limits": list(self._limits[:3])}

    def from_state(self, state: dict, time: float | None = None) -> None:
        """Restore :meth:`to_state`; ``ValueError`` names a bad entry (nothing changes).

        ``past_moves`` are refused when the free response they predict could
        overflow (``2 max|S| sum|du|`` not finite); ``time`` is unused (the
        controller holds no delayed switches).
        """
        state = entries(state, ("u0", "past_moves", "time", "clock", "limits"), "mpc")
        u0 = tuple(finite_list(state["u0"], "mpc.u0", 2))
        moves = state["past_moves"]
        if not isinstance(moves, list) or len(moves) != self.design.settle:
            raise ValueError(f"state mpc.past_moves must be a list of {self.design.settle} "
                             f"moves, got {moves!r:.60}")
        past = np.array([finite_list(m, f"mpc.past_moves[{k}]", 2) for k, m in enumerate(moves)])
        if not self._bounded(past):
            raise ValueError("state mpc.past_moves: the free response they predict overflows")
        now = finite(state["time"], "mpc.time")
        clock = SampleClock(self.design.sample_time, self.t_start)
        clock.from_state(state["clock"], "mpc.clock")
        limits = _checked(*finite_list(state["limits"], "mpc.limits", 3))
        self.u0, self.time, self.clock, self._limits = u0, now, clock, limits
        self._ring, self._head = past.reshape(-1, 2)[(-np.arange(len(past))) % len(past)], 0


def _checked(u_min, u_max, du_max) -> tuple:
    """``(u_min, u_max, du_max, daqp module or None)``; ``ValueError`` names a bad limit."""
    u_min, u_max = checked_limits(u_min, u_max)
    du_max = float(du_max)
    if not (math.isfinite(du_max) and du_max > 0.0):
        raise ValueError(f"du_max must be finite and > 0, got {du_max}")
    if not any(map(_limited, (u_min, u_max, du_max))):
        return u_min, u_max, du_max, None
    try:
        solver = importlib.import_module("daqp")
    except ImportError:
        raise ValueError("limits (u_min, u_max or du_max with magnitude < 1e10) need the QP "
                         "solver package 'daqp' (pip install daqp), which is not "
                         "installed") from None
    return u_min, u_max, du_max, solver


def _limited(value: float) -> bool:
    return abs(value) < NO_LIMIT


def _named(inputs) -> str:
    return ", ".join(f"{n} = {v}" for n, v in zip(_INPUTS, inputs))
