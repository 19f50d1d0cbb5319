"""Mamdani fuzzy inference and the sampled incremental fuzzy PI (DESIGN section 6).

Engine: triangular terms, rule tables as data, AND = min, implication = min,
aggregation = max (the paper's "Minimum" method), centroid defuzzification
computed exactly: the aggregate is piecewise linear, so it is integrated
segment by segment between its breakpoints (term corners, clip points and
the crossings of the clipped terms).

Fuzzy PI (one per loop): at sample j ``e = r - y``, ``de = e - e_prev``
(0 at the first sample), ``E = clip(GE e)``, ``DE = clip(GCE de)``,
``dU = f(E, DE)`` from the 3x3 rule base :data:`PI_RULES`, and
``u0 = clip(u0_prev + GU dU, u_min, u_max)`` held between samples.

The paper's Table II knowledge base and Fig. 5 terms are kept as data
(:data:`TABLE_II`, :data:`FIG5_TERMS`). Standard library and numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

from .interface import Block, Interface, Parameter, Port, checked_limits
from .sampling import SampleClock
from .state import boolean, entries, finite, finite_list

__all__ = ["Triangle", "MamdaniSystem", "PI_TERMS", "PI_RULES", "PI_SYSTEM",
           "FIG5_TERMS", "TABLE_II", "table_ii_system", "FuzzyPI", "INTERFACE",
           "DEFAULT_GAINS"]


@dataclass(frozen=True)
class Triangle:
    """Triangular term with feet ``a``, ``c`` and peak ``b`` (``a <= b <= c``).

    ``a == b`` or ``b == c`` gives a shoulder (membership 1 at that end).
    """

    a: float
    b: float
    c: float

    def __post_init__(self):
        if not (self.a <= self.b <= self.c) or self.a == self.c:
            raise ValueError(f"triangle needs a <= b <= c and a < c, got "
                             f"({self.a}, {self.b}, {self.c})")

    def __call__(self, x: float) -> float:
        a, b, c = self.a, self.b, self.c
        if x < a or x > c:
            return 0.0
        if x <= b:
            return 1.0 if b == a else (x - a) / (b - a)
        return 1.0 if c == b else (c - x) / (c - b)

    @property
    def centroid(self) -> float:
        """Centroid of the unclipped triangle."""
        return (self.a + self.b + self.c) / 3.0


class MamdaniSystem:
    """Mamdani inference over triangular terms with an exact centroid.

    Parameters
    ----------
    input_terms : sequence of mapping str -> Triangle
        The terms of each input, in input order.
    output_terms : mapping str -> Triangle
        The terms of the output.
    rules : mapping of tuple of str -> str
        Antecedent term names (one per input) -> consequent term name.
    universe : (float, float)
        Output universe of discourse; the aggregate is integrated over it.
    """

    def __init__(self, input_terms: Sequence[Mapping[str, Triangle]],
                 output_terms: Mapping[str, Triangle],
                 rules: Mapping[tuple, str], universe: tuple[float, float]):
        self.input_terms = [dict(terms) for terms in input_terms]
        self.output_terms = dict(output_terms)
        self.universe = (float(universe[0]), float(universe[1]))
        if not self.universe[0] < self.universe[1]:
            raise ValueError(f"universe must be (low, high) with low < high, "
                             f"got {universe}")
        self._input_names = [list(terms) for terms in self.input_terms]
        self._input_tris = [list(terms.values()) for terms in self.input_terms]
        # (a, b, c, 1/(b - a) or None, 1/(c - b) or None) per input term
        self._input_shapes = [[(t.a, t.b, t.c, 1.0 / (t.b - t.a) if t.b > t.a else None,
                                1.0 / (t.c - t.b) if t.c > t.b else None) for t in tris]
                              for tris in self._input_tris]
        self._output_names = list(self.output_terms)
        self._output_tris = list(self.output_terms.values())
        self.rules = {}
        compiled = []
        for antecedent, consequent in rules.items():
            antecedent = tuple(antecedent)
            if len(antecedent) != len(self.input_terms):
                raise ValueError(f"rule {antecedent} needs one term per input "
                                 f"({len(self.input_terms)})")
            indices = []
            for k, term in enumerate(antecedent):
                if term not in self.input_terms[k]:
                    raise ValueError(f"rule {antecedent}: input {k} has no "
                                     f"term {term!r}")
                indices.append(self._input_names[k].index(term))
            if consequent not in self.output_terms:
                raise ValueError(f"rule {antecedent}: output has no term "
                                 f"{consequent!r}")
            self.rules[antecedent] = consequent
            compiled.append((tuple(indices), self._output_names.index(consequent)))
        self._compiled = compiled

    def levels(self, *inputs: float) -> list[float]:
        """Clip level of each output term: max over its rules of min(memberships)."""
        if len(inputs) != len(self._input_tris):
            raise ValueError(f"need {len(self._input_tris)} inputs, got {len(inputs)}")
        memberships = [_memberships(x, shapes) for x, shapes in zip(inputs, self._input_shapes)]
        levels = [0.0] * len(self._output_tris)
        if len(memberships) == 2:                # the PI case: inline the min
            first, second = memberships
            for (i, j), out in self._compiled:
                w = first[i] if first[i] < second[j] else second[j]
                if w > levels[out]:
                    levels[out] = w
            return levels
        for indices, out in self._compiled:
            w = min(memberships[k][i] for k, i in enumerate(indices))
            if w > levels[out]:
                levels[out] = w
        return levels

    def infer(self, *inputs: float) -> float:
        """Crisp output: exact centroid of the aggregated output set.

        Raises
        ------
        ValueError
            If no rule fires (the aggregate is empty).
        """
        return clipped_centroid(self._output_tris, self.levels(*inputs),
                                self.universe)

    __call__ = infer


def _memberships(x: float, shapes) -> list[float]:
    out = []
    for a, b, c, rise, fall in shapes:
        if x < a or x > c:
            out.append(0.0)
        elif x <= b:
            out.append(1.0 if rise is None else (x - a) * rise)
        else:
            out.append(1.0 if fall is None else (c - x) * fall)
    return out


def clipped_centroid(terms: Sequence[Triangle], levels: Sequence[float],
                     universe: tuple[float, float]) -> float:
    """Exact centroid of ``max_k min(levels[k], terms[k](y))`` over ``universe``.

    Each clipped triangle is a trapezoid; their maximum is linear between the
    trapezoids' corners and the points where two of them cross, so it is
    integrated exactly segment by segment.

    Parameters
    ----------
    terms : sequence of Triangle
    levels : sequence of float
        Clip level of each term, in [0, 1].
    universe : (float, float)

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If the aggregate has zero area.
    """
    lo, hi = universe
    # trapezoids (a, left top, right top, c, level) of the terms that fire,
    # and the lines y = s x + k through their rising edge, top, falling edge
    shapes, edges = [], []
    points = [lo, hi]
    for tri, h in zip(terms, levels):
        if h > 0.0:
            a, b, c = tri.a, tri.b, tri.c
            left, right = a + h * (b - a), c - h * (c - b)
            shapes.append((a, left, right, c, h))
            points += (a, left, right, c)
            lines = [(left, right, 0.0, h)]
            if left > a:
                slope = h / (left - a)
                lines.append((a, left, slope, -slope * a))
            if c > right:
                slope = -h / (c - right)
                lines.append((right, c, slope, -slope * c))
            edges.append(lines)
    if not shapes:
        raise ValueError("no rule fires: the aggregated output set is empty")
    # where an edge or top of one trapezoid meets one of another
    for i in range(len(shapes)):
        a1, c1 = shapes[i][0], shapes[i][3]
        for j in range(i + 1, len(shapes)):
            if c1 <= shapes[j][0] or shapes[j][3] <= a1:
                continue                          # disjoint supports
            for x0, x1, s1, k1 in edges[i]:
                for y0, y1, s2, k2 in edges[j]:
                    if s1 != s2:
                        x = (k2 - k1) / (s1 - s2)
                        if x0 < x < x1 and y0 < x < y1:
                            points.append(x)
    grid = sorted(set(p for p in points if lo <= p <= hi))
    values = []
    for p in grid:
        best = 0.0
        for a, l, r, c, h in shapes:
            if a < p < c:
                if p < l:
                    m = h * (p - a) / (l - a)
                elif p > r:
                    m = h * (c - p) / (c - r)
                else:
                    m = h
            elif (p == a and l == a) or (p == c and r == c):
                m = h                              # a shoulder at the end of the support
            else:
                continue
            if m > best:
                best = m
        values.append(best)
    area = moment = 0.0
    p, fp = grid[0], values[0]
    for q, fq in zip(grid[1:], values[1:]):
        width = q - p
        area += width * (fp + fq)
        moment += width * (p * (2.0 * fp + fq) + q * (fp + 2.0 * fq))
        p, fp = q, fq
    if area <= 0.0:
        raise ValueError("no rule fires: the aggregated output set is empty")
    return moment / (3.0 * area)


# -- the paper's 3x3 PI rule base (DESIGN section 6) ---------------------------
PI_TERMS = {"N": Triangle(-1.0, -1.0, 0.0), "Z": Triangle(-1.0, 0.0, 1.0),
            "P": Triangle(0.0, 1.0, 1.0)}

#: rows E = N, Z, P; columns DE = N, Z, P; entries dU
PI_TABLE = (("N", "N", "Z"),
            ("N", "Z", "P"),
            ("Z", "P", "P"))

PI_RULES = {(e, de): PI_TABLE[i][j]
            for i, e in enumerate("NZP") for j, de in enumerate("NZP")}

PI_SYSTEM = MamdaniSystem([PI_TERMS, PI_TERMS], PI_TERMS, PI_RULES, (-1.0, 1.0))


# -- the paper's Table II knowledge base and Fig. 5 terms, as data -------------
#: Fig. 5 terms on a normalised universe [0, 1] (the paper prints no numbers).
FIG5_TERMS = {
    "ore_size": {"SMALL": Triangle(0.0, 0.0, 0.5), "MEDIUM": Triangle(0.0, 0.5, 1.0),
                 "HIGH": Triangle(0.5, 1.0, 1.0)},
    "feed_water": {"SMALL": Triangle(0.0, 0.0, 0.5), "MEDIUM": Triangle(0.0, 0.5, 1.0),
                   "LARGE": Triangle(0.5, 1.0, 1.0)},
    "product_size": {"SMALL": Triangle(0.0, 0.0, 0.5), "MEDIUM": Triangle(0.0, 0.5, 1.0),
                     "LARGE": Triangle(0.5, 1.0, 1.0)},
}

#: Table II: rule set -> feed water row -> consequents for ore size SMALL, MEDIUM, HIGH.
TABLE_II = {
    "EXACT SIZE": {"SMALL": ("SMALL", "SMALL", "MEDIUM"),
                   "MEDIUM": ("SMALL", "MEDIUM", "LARGE"),
                   "LARGE": ("SMALL", "MEDIUM", "LARGE")},
    "OTHER SIZES": {"SMALL": ("SMALL", "MEDIUM", "LARGE"),
                    "MEDIUM": ("SMALL", "MEDIUM", "LARGE"),
                    "LARGE": ("MEDIUM", "LARGE", "LARGE")},
}


def table_ii_system(rule_set: str) -> MamdaniSystem:
    """Mamdani system (inputs ore size, feed water) of one Table II rule set."""
    try:
        table = TABLE_II[rule_set]
    except KeyError:
        raise ValueError(f"Table II has rule sets {sorted(TABLE_II)}, "
                         f"not {rule_set!r}") from None
    ore_terms = list(FIG5_TERMS["ore_size"])
    rules = {(ore, water): row[k]
             for water, row in table.items() for k, ore in enumerate(ore_terms)}
    return MamdaniSystem([FIG5_TERMS["ore_size"], FIG5_TERMS["feed_water"]],
                         FIG5_TERMS["product_size"], rules, (0.0, 1.0))


# -- sampled incremental fuzzy PI -----------------------------------------------
#: Default gains per loop (GE, GCE, GU); how they were chosen is in the README.
DEFAULT_GAINS = {1: (5.5, 10.0, -0.028), 2: (8.1, 16.0, 0.009)}

INTERFACE = Interface(
    name="FuzzyPrefilter",
    description="sampled incremental Mamdani fuzzy PI (outer loop)",
    inputs=(
        Port("r", "set point of the loop"),
        Port("y", "measured output of the loop"),
    ),
    outputs=(
        Port("u0", "control action before the Idob", ("r", "y"),
             ("GE", "GU", "u_min", "u_max", "u_start")),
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
        The inference ``f``; :data:`PI_SYSTEM` by default.
    """

    interface = INTERFACE

    def __init__(self, GE: float, GCE: float, GU: float, sample_time: float = 1.0,
                 u_min: float = -1e10, u_max: float = 1e10, u_start: float = 0.0,
                 t_start: float = 0.0, system: MamdaniSystem = PI_SYSTEM):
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
    def from_parameters(cls, values=None, t_start: float = 0.0) -> "FuzzyPI":
        """Build from the parameters of :data:`INTERFACE`."""
        p = INTERFACE.resolve(values)
        return cls(p["GE"], p["GCE"], p["GU"], p["sample_time"], p["u_min"],
                   p["u_max"], p["u_start"], t_start)

    def tune(self, values: dict) -> None:
        """Change tunable parameters (gains and limits) between steps."""
        unknown = set(values) - {"GE", "GCE", "GU", "u_min", "u_max"}
        if unknown:
            raise ValueError(f"FuzzyPrefilter parameters {sorted(unknown)} are fixed "
                             f"after initialisation")
        gains = [float(values.get(name, getattr(self, name))) for name in ("GE", "GCE", "GU")]
        limits = checked_limits(values.get("u_min", self.u_min), values.get("u_max", self.u_max))
        self.set_gains(*gains)          # checked before anything changes
        self.u_min, self.u_max = limits
        self._last = None

    def set_gains(self, GE: float, GCE: float, GU: float) -> None:
        """Change the gains; ``ValueError`` names a non-finite one (nothing changes then)."""
        for name, value in (("GE", GE), ("GCE", GCE), ("GU", GU)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        self.GE, self.GCE, self.GU = float(GE), float(GCE), float(GU)
        self._last = None

    def set_limits(self, u_min: float, u_max: float) -> None:
        """Change the saturation; ``ValueError`` if ``u_min > u_max``."""
        self.u_min, self.u_max = checked_limits(u_min, u_max)
        self._last = None

    def reset(self) -> None:
        self.clock = SampleClock(self.clock.sample_time, self.t_start)
        self.time = self.t_start
        self.u0 = min(max(self.u_start, self.u_min), self.u_max)
        self.e_prev = 0.0
        self.sampled = False
        self._last = None

    def _compute(self, r: float, y: float) -> tuple[float, float]:
        """``(u0, e)`` at a sample; kept so ``do_step`` reuses what ``evaluate`` computed."""
        last = self._last
        if last is not None and last[0] == self.time and last[1] == r and last[2] == y:
            return last[3]
        e = r - y
        if e - e != 0.0:
            raise ValueError(f"FuzzyPrefilter: the error r - y overflows (r = {r}, y = {y})")
        de = e - self.e_prev if self.sampled else 0.0
        E = min(max(self.GE * e, -1.0), 1.0)
        DE = min(max(self.GCE * de, -1.0), 1.0)
        du = self.system.infer(E, DE)
        result = (min(max(self.u0 + self.GU * du, self.u_min), self.u_max), e)
        self._last = (self.time, r, y, result)
        return result

    def evaluate_trusted(self, inputs) -> tuple[float]:
        """``(u0,)`` at the current communication point for ``(r, y)``."""
        r, y = inputs
        if not self.clock.is_due(self.time):
            return (self.u0,)
        return (self._compute(r, y)[0],)

    def do_step_trusted(self, t: float, h: float, inputs) -> None:
        """Commit the sample at ``t`` (if due) and hold ``u0`` to ``t + h``."""
        r, y = inputs
        if self.clock.is_due(t):
            u0, e = self._compute(r, y)              # may refuse: nothing changed yet
            next_index = self.clock.index_after(t)
            self.u0, self.e_prev, self.sampled = u0, e, True
            self.clock.next_index = next_index
        self.time = t + h
        self._last = None

    def to_state(self) -> dict:
        return {"u0": self.u0, "e_prev": self.e_prev, "sampled": self.sampled,
                "time": self.time, "clock": self.clock.to_state(),
                "gains": [self.GE, self.GCE, self.GU],
                "limits": [self.u_min, self.u_max]}

    def from_state(self, state: dict) -> None:
        """Restore :meth:`to_state`; ``ValueError`` names a bad entry (nothing changes)."""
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
        self._last = None
