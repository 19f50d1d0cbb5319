"""Mamdani fuzzy inference over triangular terms with an exact centroid (DESIGN section 6).

Triangular terms, rule tables as data, and two inference methods
(:data:`INFERENCES`, indexed by the FuzzyPrefilter parameter ``inference``):

``"min-max"`` (0, the paper's "Minimum" method)
    AND = min, implication = min (each consequent clipped at its rule's
    strength), aggregation = max. The aggregate is piecewise linear, so its
    centroid is integrated exactly segment by segment between its
    breakpoints (term corners, clip points and the crossings of the clipped
    terms): :func:`clipped_centroid`.
``"product-sum"`` (1, Mizumoto's product-sum-gravity)
    AND = product, implication = product (each consequent scaled by its
    rule's strength), aggregation = sum. With ``W_k`` the summed strength of
    the rules that conclude term ``k`` and ``A_k``, ``M_k = A_k c_k`` the
    term's area and first moment within the universe, the centroid is
    exactly ``sum W_k M_k / sum W_k A_k``: :func:`scaled_centroid`.

Standard library only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

__all__ = ["INFERENCES", "Triangle", "MamdaniSystem", "clipped_centroid", "scaled_centroid"]

#: the inference methods, in the order of the FuzzyPrefilter parameter ``inference``
INFERENCES = ("min-max", "product-sum")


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

    def integrals(self, lo: float, hi: float) -> tuple[float, float]:
        """``(area, first moment)`` of the term over ``[lo, hi]``, exactly.

        A term that reaches past the interval is cut there (so the moment
        over the area is not :attr:`centroid` then).
        """
        area = moment = 0.0
        for p, q in ((self.a, self.b), (self.b, self.c)):   # rising, falling edge
            p, q = max(p, lo), min(q, hi)
            if q > p:
                fp, fq = self(p), self(q)
                area += (q - p) * (fp + fq) / 2.0
                moment += (q - p) * (p * (2.0 * fp + fq) + q * (fp + 2.0 * fq)) / 6.0
        return area, moment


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
        Output universe of discourse; the aggregate is integrated over it
        (output terms reaching past it are cut there).
    inference : str
        One of :data:`INFERENCES`; ``"min-max"`` (the paper's) by default.
    """

    def __init__(self, input_terms: Sequence[Mapping[str, Triangle]],
                 output_terms: Mapping[str, Triangle],
                 rules: Mapping[tuple, str], universe: tuple[float, float],
                 inference: str = "min-max"):
        self.input_terms = [dict(terms) for terms in input_terms]
        self.output_terms = dict(output_terms)
        self.universe = (float(universe[0]), float(universe[1]))
        if not self.universe[0] < self.universe[1]:
            raise ValueError(f"universe must be (low, high) with low < high, "
                             f"got {universe}")
        if inference not in INFERENCES:
            raise ValueError(f"inference must be one of {INFERENCES}, got {inference!r}")
        self.inference = inference
        self._product = inference == "product-sum"
        self._input_names = [list(terms) for terms in self.input_terms]
        self._input_tris = [list(terms.values()) for terms in self.input_terms]
        # (a, b, c, 1/(b - a) or None, 1/(c - b) or None) per input term
        self._input_shapes = [[(t.a, t.b, t.c, 1.0 / (t.b - t.a) if t.b > t.a else None,
                                1.0 / (t.c - t.b) if t.c > t.b else None) for t in tris]
                              for tris in self._input_tris]
        self._output_names = list(self.output_terms)
        self._output_tris = list(self.output_terms.values())
        # (area, moment) of each output term within the universe (product-sum)
        self._integrals = [t.integrals(*self.universe) for t in self._output_tris]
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
        """Strength of each output term.

        min-max: its clip level, the max over its rules of min(memberships);
        product-sum: its weight, the sum over its rules of prod(memberships).
        """
        return self._weights(inputs) if self._product else self._clip_levels(inputs)

    def _memberships(self, inputs) -> list[list[float]]:
        if len(inputs) != len(self._input_tris):
            raise ValueError(f"need {len(self._input_tris)} inputs, got {len(inputs)}")
        return [_memberships(x, shapes) for x, shapes in zip(inputs, self._input_shapes)]

    def _clip_levels(self, inputs) -> list[float]:
        memberships = self._memberships(inputs)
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

    def _weights(self, inputs) -> list[float]:
        memberships = self._memberships(inputs)
        weights = [0.0] * len(self._output_tris)
        for indices, out in self._compiled:
            w = 1.0
            for k, i in enumerate(indices):
                w *= memberships[k][i]
            weights[out] += w
        return weights

    def infer(self, *inputs: float) -> float:
        """Crisp output: exact centroid of the aggregated output set.

        Raises
        ------
        ValueError
            If no rule fires (the aggregate is empty).
        """
        if self._product:
            return scaled_centroid(self._integrals, self._weights(inputs))
        return clipped_centroid(self._output_tris, self._clip_levels(inputs), self.universe)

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
    for i, (a1, _, _, c1, _) in enumerate(shapes):
        for j in range(i + 1, len(shapes)):
            if c1 <= shapes[j][0] or shapes[j][3] <= a1:
                continue                          # disjoint supports
            for x0, x1, s1, k1 in edges[i]:
                for y0, y1, s2, k2 in edges[j]:
                    if s1 != s2:
                        x = (k2 - k1) / (s1 - s2)
                        if x0 < x < x1 and y0 < x < y1:
                            points.append(x)
    # the aggregate at each breakpoint, integrated (trapezoids) as it goes
    area = moment = 0.0
    p = fp = None
    for q in sorted({x for x in points if lo <= x <= hi}):
        fq = 0.0
        for a, top_left, r, c, h in shapes:
            if a < q < c:
                if q < top_left:
                    m = h * (q - a) / (top_left - a)
                elif q > r:
                    m = h * (c - q) / (c - r)
                else:
                    m = h
            elif (q == a and top_left == a) or (q == c and r == c):
                m = h                              # a shoulder at the end of the support
            else:
                continue
            if m > fq:
                fq = m
        if p is not None:
            width = q - p
            area += width * (fp + fq)
            moment += width * (p * (2.0 * fp + fq) + q * (fp + 2.0 * fq))
        p, fp = q, fq
    if area <= 0.0:
        raise ValueError("no rule fires: the aggregated output set is empty")
    return moment / (3.0 * area)


def scaled_centroid(integrals: Sequence[tuple[float, float]],
                    weights: Sequence[float]) -> float:
    """Exact centroid of ``sum_k weights[k] * term_k(y)`` over the universe.

    Product implication scales each term (its centroid stays), sum
    aggregation adds the scaled terms, so the centroid is
    ``sum w_k M_k / sum w_k A_k``.

    Parameters
    ----------
    integrals : sequence of (float, float)
        ``(A_k, M_k)``: area and first moment of each term within the
        universe (:meth:`Triangle.integrals`).
    weights : sequence of float
        Summed rule strength of each term, >= 0.

    Raises
    ------
    ValueError
        If the aggregate has zero area.
    """
    area = moment = 0.0
    for (a, m), w in zip(integrals, weights):
        area += w * a
        moment += w * m
    if area <= 0.0:
        raise ValueError("no rule fires: the aggregated output set is empty")
    return moment / area
