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

from .interface import Interface, Parameter, Port, checked_limits
from .sampling import SampleClock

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

    def pieces(self, level: float):
        """Linear pieces ``(x0, x1, slope, intercept)`` of ``min(level, self)``."""
        a, b, c = self.a, self.b, self.c
        left = a + level * (b - a)
        right = c - level * (c - b)
        out = []
        if b > a:
            slope = 1.0 / (b - a)
            out.append((a, left, slope, -a * slope))
        out.append((left, right, 0.0, level))
        if c > b:
            slope = -1.0 / (c - b)
            out.append((right, c, slope, -c * slope))
        return out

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
        memberships = [[tri(x) for tri in tris]
                       for x, tris in zip(inputs, self._input_tris)]
        levels = [0.0] * len(self._output_tris)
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


def clipped_centroid(terms: Sequence[Triangle], levels: Sequence[float],
                     universe: tuple[float, float]) -> float:
    """Exact centroid of ``max_k min(levels[k], terms[k](y))`` over ``universe``.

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
    pieces = []
    for tri, level in zip(terms, levels):
        if level > 0.0:
            pieces.extend(tri.pieces(level))
    if not pieces:
        raise ValueError("no rule fires: the aggregated output set is empty")
    points = {lo, hi}
    for x0, x1, _, _ in pieces:
        points.add(x0)
        points.add(x1)
    # crossings of any two pieces inside both of their spans
    for i in range(len(pieces)):
        x0, x1, s0, c0 = pieces[i]
        for j in range(i + 1, len(pieces)):
            y0, y1, s1, c1 = pieces[j]
            if s0 != s1:
                x = (c1 - c0) / (s0 - s1)
                if max(x0, y0) < x < min(x1, y1):
                    points.add(x)
    grid = sorted(p for p in points if lo <= p <= hi)
    active = [(tri, level) for tri, level in zip(terms, levels) if level > 0.0]
    values = []
    for p in grid:
        best = 0.0
        for tri, level in active:
            m = tri(p)
            if m > level:
                m = level
            if m > best:
                best = m
        values.append(best)
    area = moment = 0.0
    for k in range(len(grid) - 1):
        p, q = grid[k], grid[k + 1]
        fp, fq = values[k], values[k + 1]
        width = q - p
        area += width * (fp + fq) / 2.0
        moment += width * (p * (2.0 * fp + fq) + q * (fp + 2.0 * fq)) / 6.0
    if area <= 0.0:
        raise ValueError("no rule fires: the aggregated output set is empty")
    return moment / area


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


class FuzzyPI:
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
        self.set_gains(values.get("GE", self.GE), values.get("GCE", self.GCE),
                       values.get("GU", self.GU))
        self.set_limits(values.get("u_min", self.u_min), values.get("u_max", self.u_max))

    def set_gains(self, GE: float, GCE: float, GU: float) -> None:
        """Change the gains; ``ValueError`` names a non-finite one."""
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
        e = r - y
        de = e - self.e_prev if self.sampled else 0.0
        E = min(max(self.GE * e, -1.0), 1.0)
        DE = min(max(self.GCE * de, -1.0), 1.0)
        du = self.system.infer(E, DE)
        return min(max(self.u0 + self.GU * du, self.u_min), self.u_max), e

    def evaluate(self, inputs) -> tuple[float]:
        """``(u0,)`` at the current communication point for ``(r, y)``."""
        r, y = INTERFACE.check_inputs(inputs)
        if not self.clock.is_due(self.time):
            return (self.u0,)
        return (self._compute(r, y)[0],)

    def do_step(self, t: float, h: float, inputs) -> None:
        """Commit the sample at ``t`` (if due) and hold ``u0`` to ``t + h``."""
        r, y = INTERFACE.check_inputs(inputs)
        self.time = t
        if self.clock.is_due(t):
            self.u0, self.e_prev = self._compute(r, y)
            self.sampled = True
            self.clock.consume(t)
        self.time = t + h

    def to_state(self) -> dict:
        return {"u0": self.u0, "e_prev": self.e_prev, "sampled": self.sampled,
                "time": self.time, "clock": self.clock.to_state(),
                "gains": [self.GE, self.GCE, self.GU],
                "limits": [self.u_min, self.u_max]}

    def from_state(self, state: dict) -> None:
        self.u0 = float(state["u0"])
        self.e_prev = float(state["e_prev"])
        self.sampled = bool(state["sampled"])
        self.time = float(state["time"])
        self.clock.from_state(state["clock"])
        self.set_gains(*state["gains"])
        self.set_limits(*state["limits"])
