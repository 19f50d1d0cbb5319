"""Mamdani fuzzy inference over triangular terms with an exact centroid (DESIGN section 6).

Triangular terms, rule tables as data, AND = min, implication = min,
aggregation = max (the paper's "Minimum" method), centroid defuzzification
computed exactly: the aggregate is piecewise linear, so it is integrated
segment by segment between its breakpoints (term corners, clip points and
the crossings of the clipped terms). Standard library only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

__all__ = ["Triangle", "MamdaniSystem", "clipped_centroid"]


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
        for a, top_left, r, c, h in shapes:
            if a < p < c:
                if p < top_left:
                    m = h * (p - a) / (top_left - a)
                elif p > r:
                    m = h * (c - p) / (c - r)
                else:
                    m = h
            elif (p == a and top_left == a) or (p == c and r == c):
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
