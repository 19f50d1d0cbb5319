"""The sampled incremental fuzzy PI, one per loop (DESIGN section 6).

At sample j ``e = r - y``, ``de = e - e_prev`` (0 at the first sample),
``E = clip(GE e)``, ``DE = clip(GCE de)``, ``dU = f(E, DE)`` from the 3x3
rule base :data:`~components.runtime.fuzzy_rules.PI_RULES` (output terms
and inference chosen by ``output_span`` and ``inference``), and
``u0 = clip(u0_prev + GU dU, u_min, u_max)`` held between samples.
Standard library only.
"""

from __future__ import annotations

import math

from .fuzzy_engine import MamdaniSystem
from .fuzzy_rules import pi_system
from .interface import Block, Interface, Parameter, Port, checked_limits
from .sampling import SampleClock
from .state import boolean, entries, finite, finite_list

__all__ = ["FuzzyPI", "INTERFACE", "DEFAULT_GAINS", "SPAN2_GAINS"]


# -- sampled incremental fuzzy PI -----------------------------------------------
#: Default gains per loop (GE, GCE, GU); how they were chosen: docs/deviations.md.
DEFAULT_GAINS = {1: (5.5, 10.0, -0.028), 2: (8.1, 16.0, 0.009)}
#: Gains per loop (GE, GCE, GU) for ``output_span = 2``, ``inference = 0`` (with
#: DEFAULT_GAINS that loop is unstable), from ``python -m scenarios.studies.tune_gains
#: --output-span 2 --inference 0 --start 5.5 10 -0.0056 8.1 16 0.0018 --max-evaluations 360``.
SPAN2_GAINS = {1: (10.0, 8.0, -0.0028), 2: (1.3, 20.0, 0.023)}

INTERFACE = Interface(
    name="FuzzyPrefilter",
    description="sampled incremental Mamdani fuzzy PI (outer loop)",
    inputs=(
        Port("r", "set point of the loop"),
        Port("y", "measured output of the loop"),
    ),
    outputs=(
        Port("u0", "control action before the Idob", ("r", "y"),
             ("GE", "GU", "u_min", "u_max", "u_start", "output_span", "inference")),
    ),
    parameters=(
        Parameter("GE", DEFAULT_GAINS[1][0], "error gain: E = clip(GE e)",
                  tunable=True),
        Parameter("GCE", DEFAULT_GAINS[1][1],
                  "error-change gain: DE = clip(GCE de)", tunable=True),
        Parameter("GU", DEFAULT_GAINS[1][2],
                  "output gain: u0 += GU dU; its sign is the loop direction",
                  tunable=True),
        Parameter("sample_time", 1.0,
                  "sample time in s; 0 samples at every communication point"),
        Parameter("u_min", -1e10, "lower limit of u0", tunable=True),
        Parameter("u_max", 1e10, "upper limit of u0", tunable=True),
        Parameter("u_start", 0.0, "u0 before the first sample"),
        Parameter("output_span", 1,
                  "output terms: 1 = cut to [-1, 1] (the paper's, zero gain at the origin), "
                  "2 = full triangles on [-2, 2]", minimum=1, maximum=2),
        Parameter("inference", 0,
                  "0 = min AND, min implication, max aggregation (the paper's); "
                  "1 = product AND, product implication, sum aggregation",
                  minimum=0, maximum=1),
    ),
)


class FuzzyPI(Block):
    """Sampled incremental fuzzy PI: ``u0 += GU * f(clip(GE e), clip(GCE de))``.

    Parameters
    ----------
    GE, GCE, GU : float
        Error, error-change and output gains.
    sample_time : float
        Sample time in s; 0 samples at every communication point.
    u_min, u_max : float
        Saturation of ``u0``.
    u_start : float
        ``u0`` before the first sample.
    t_start : float
        Time of the first sample instant.
    system : MamdaniSystem, optional
        The inference ``f``; by default the PI system of ``output_span`` and
        ``inference`` (:func:`~components.runtime.fuzzy_rules.pi_system`).
    output_span : int
        1: output terms cut to [-1, 1] (the paper's); 2: full triangles on [-2, 2].
    inference : int
        0: min-max (the paper's); 1: product-sum.
    """

    interface = INTERFACE

    def __init__(self, GE: float, GCE: float, GU: float, sample_time: float = 1.0,
                 u_min: float = -1e10, u_max: float = 1e10, u_start: float = 0.0,
                 t_start: float = 0.0, system: MamdaniSystem | None = None,
                 output_span: int = 1, inference: int = 0):
        if system is None:
            system = pi_system(output_span, inference)
        self.set_gains(GE, GCE, GU)
        self.set_limits(u_min, u_max)
        if not math.isfinite(u_start):
            raise ValueError(f"u_start must be finite, got {u_start}")
        self.u_start = float(u_start)
        self.system = system
        self.t_start = float(t_start)
        self.clock = SampleClock(sample_time, t_start)
        self.reset()

    @classmethod
    def from_parameters(cls, values=None, t_start: float = 0.0, work=None) -> "FuzzyPI":
        """Build from the parameters of :data:`INTERFACE` (no bounded loop: ``work`` unused)."""
        p = INTERFACE.resolve(values)
        return cls(p["GE"], p["GCE"], p["GU"], p["sample_time"], p["u_min"],
                   p["u_max"], p["u_start"], t_start, output_span=p["output_span"],
                   inference=p["inference"])

    def retune(self, values: dict) -> None:
        """Change gains and limits between steps (all checked before anything changes)."""
        gains = [float(values.get(name, getattr(self, name))) for name in ("GE", "GCE", "GU")]
        limits = checked_limits(values.get("u_min", self.u_min), values.get("u_max", self.u_max))
        self.set_gains(*gains)
        self.u_min, self.u_max = limits

    def set_gains(self, GE: float, GCE: float, GU: float) -> None:
        """Change the gains; ``ValueError`` names a non-finite one (nothing changes then)."""
        for name, value in (("GE", GE), ("GCE", GCE), ("GU", GU)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        self.GE, self.GCE, self.GU = float(GE), float(GCE), float(GU)

    def set_limits(self, u_min: float, u_max: float) -> None:
        """Change the saturation; ``ValueError`` if ``u_min > u_max``."""
        self.u_min, self.u_max = checked_limits(u_min, u_max)

    def reset(self) -> None:
        self.clock = SampleClock(self.clock.sample_time, self.t_start)
        self.time = self.t_start
        self.u0 = min(max(self.u_start, self.u_min), self.u_max)
        self.e_prev = 0.0
        self.sampled = False

    def _compute(self, r: float, y: float) -> tuple[float, float]:
        """``(u0, e)`` at a sample for the inputs ``(r, y)``."""
        e = r - y
        if e - e != 0.0:
            raise ValueError(f"FuzzyPrefilter: the error r - y overflows (r = {r}, y = {y})")
        de = e - self.e_prev if self.sampled else 0.0
        E = min(max(self.GE * e, -1.0), 1.0)
        DE = min(max(self.GCE * de, -1.0), 1.0)
        du = self.system.infer(E, DE)
        u0 = min(max(self.u0 + self.GU * du, self.u_min), self.u_max)
        if u0 - u0 != 0.0:
            raise ValueError(f"FuzzyPrefilter: the inputs r = {r}, y = {y} make an output "
                             f"non-finite (u0 = {u0})")
        return u0, e

    def evaluate_trusted(self, inputs) -> tuple[float]:
        """``(u0,)`` at the current communication point for ``(r, y)``."""
        r, y = inputs
        if not self.clock.is_due(self.time):
            return (self.u0,)
        return (self._compute(r, y)[0],)

    def do_step_trusted(self, t: float, h: float, inputs, evaluated=None) -> None:
        """Commit the sample at ``t`` (if due) and hold ``u0`` to ``t + h``."""
        r, y = inputs
        if self.clock.is_due(t):
            # may refuse: nothing changed yet
            u0, e = self._compute(r, y) if evaluated is None else (evaluated[0], r - y)
            next_index = self.clock.index_after(t)
            self.u0, self.e_prev, self.sampled = u0, e, True
            self.clock.next_index = next_index
        self.time = t + h

    def to_state(self) -> dict:
        return {"u0": self.u0, "e_prev": self.e_prev, "sampled": self.sampled,
                "time": self.time, "clock": self.clock.to_state(),
                "gains": [self.GE, self.GCE, self.GU],
                "limits": [self.u_min, self.u_max]}

    def from_state(self, state: dict, time: float | None = None) -> None:
        """Restore :meth:`to_state`; ``ValueError`` names a bad entry (nothing changes).

        ``time`` (the FMU's) is unused: this block queues no delayed switches.
        """
        state = entries(state, ("u0", "e_prev", "sampled", "time", "clock", "gains",
                                "limits"), "fuzzy")
        u0 = finite(state["u0"], "fuzzy.u0")
        e_prev = finite(state["e_prev"], "fuzzy.e_prev")
        sampled = boolean(state["sampled"], "fuzzy.sampled")
        now = finite(state["time"], "fuzzy.time")
        clock = SampleClock(self.clock.sample_time, self.t_start)
        clock.from_state(state["clock"], "fuzzy.clock")
        gains = finite_list(state["gains"], "fuzzy.gains", 3)
        u_min, u_max = checked_limits(*finite_list(state["limits"], "fuzzy.limits", 2))
        self.set_gains(*gains)
        self.u0, self.e_prev, self.sampled, self.time = u0, e_prev, sampled, now
        self.clock, self.u_min, self.u_max = clock, u_min, u_max
