"""A plant file's stated spread (``[monte_carlo] spread = p``): the elements it allows.

Each parameter of an element may be off by a factor in ``[1 - p, 1 + p]``:

- in section 5's form its ``K, zero, T1, T2, delay``;
- in coefficient form its gain ``N(0)/D(0)``, its time scale ``f`` (``N(f s)/D(f s)``: every
  pole and zero moves to ``1/f`` of itself, so ``D`` stays stable and a RHP zero stays
  one) and its delay.

:func:`perturbed` applies five factors (in the order of section 5's fields; an element in
coefficient form takes those of ``K``, ``T1`` and ``delay``); the Monte Carlo study draws
them (:func:`scenarios.studies.monte_carlo.draw_plant`), and :func:`corners` gives the
elements at every corner of the box, against which the design analysis takes the robust
bound of a plant file with a spread and no ``[real]`` table (:mod:`components.design`).
"""

from __future__ import annotations

import itertools

from .runtime.plant import FIELDS, ElementParameters, RationalElement

__all__ = ["perturbed", "corners"]


def perturbed(element, factors):
    """``element`` (either form) with its parameters scaled by ``factors`` (five, in the
    order ``K, zero, T1, T2, delay``; module docstring)."""
    if isinstance(element, RationalElement):
        gain, scale, delay = factors[0], factors[2], factors[4]

        def scaled(c):          # c(f s): the coefficient of s^k times f^k
            return tuple(float(v) * scale ** (len(c) - 1 - k) for k, v in enumerate(c))
        return RationalElement(tuple(gain * v for v in scaled(element.num)),
                               scaled(element.den), element.delay * delay)
    return ElementParameters(*(getattr(element, f) * factor for f, factor in zip(FIELDS, factors)))


def corners(element, spread: float) -> list:
    """The distinct elements at the corners of ``element``'s box of relative half-width
    ``spread`` (up to 32 in section 5's form, 8 in coefficient form)."""
    moving = (0, 2, 4) if isinstance(element, RationalElement) else range(len(FIELDS))
    found = []
    for signs in itertools.product((-1.0, 1.0), repeat=len(moving)):
        factors = [1.0] * len(FIELDS)
        for k, sign in zip(moving, signs):
            factors[k] = 1.0 + sign * spread
        corner = perturbed(element, factors)
        if corner not in found:
            found.append(corner)
    return found
